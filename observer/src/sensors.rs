//! Sensor models: load cell and encoders (DESIGN §6).
