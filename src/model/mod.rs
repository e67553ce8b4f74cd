//! PHYSICS: the two-link leg with series-elastic actuators (`docs/model.md`), exactly.
//!
//! Pure and total: no I/O, no allocation in the step loop, no panic. A [`Genome`] becomes a
//! [`Leg`] through [`Leg::new`], which rejects anything that cannot be simulated with a
//! [`GenomeError`] naming the field; [`Leg::simulate`] then always returns a [`Jump`].

mod columns;
mod error;
mod genome;
mod jump;
mod kernel;
pub mod kinematics;
mod lanes;
pub mod params;
mod robot;
mod sim;

pub use columns::{TRAJECTORY_COLUMNS, trajectory_row};
pub use error::{GenomeError, Scope};
pub use genome::{Genome, Profile, Variant};
pub use genome::{MAX_OSCILLATION_STEP, MAX_PROFILE_STEPS, oscillation_step};
pub use jump::{EndReason, Jump, Penalties, Recorder, Sample, Trajectory};
pub use robot::{
    DT_RANGE, LINK_RANGE, MAX_T_MAX, Motor, MotorFields, MotorInput, NamedRobot, PAPER_FIT_N_H,
    Robot, RobotInput,
};
pub use sim::{
    Lanes, Leg, set_lanes, simulate_batch, simulate_batch_mechanical,
    simulate_batch_mechanical_with, simulate_batch_with,
};

/// Validate and simulate one genome: the convenience form of [`Leg::new`] + [`Leg::simulate`].
pub fn simulate(genome: &Genome, variant: Variant) -> Result<Jump, GenomeError> {
    Ok(Leg::new(genome, variant)?.simulate())
}
