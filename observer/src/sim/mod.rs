//! Simulator of the tethered rig and of free flight (DESIGN §6).
