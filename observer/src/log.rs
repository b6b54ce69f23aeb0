//! CSV logs: validated reader and atomic writer (DESIGN §6).
