//! Generalized-momentum observer (DESIGN §5).
