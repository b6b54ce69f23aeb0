//! The flapping gait: joint angle trajectories of the crank phase (DESIGN §6).
