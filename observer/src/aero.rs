//! Quasi-steady blade-element aerodynamics, the synthetic ground truth (DESIGN §6).
