//! MLP force regression baseline (DESIGN §7).
