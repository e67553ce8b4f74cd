//! Numerical checks shared by the model and optimiser tests: closeness with a floor, central
//! differences, every number a jump gives, bit-exact text of records and states, a trial run
//! in a thread pool of a chosen size, and the test functions more than one optimiser meets.

use evojump::ga::{GenerationRecord, StepOutput, TrialState};
use evojump::model::{Jump, Motor};

/// `|actual − expected| ≤ tolerance·max(|expected|, floor)`, with a message naming `what`.
pub fn assert_close(what: &str, actual: f64, expected: f64, tolerance: f64, floor: f64) {
    let scale = expected.abs().max(floor);
    assert!(
        (actual - expected).abs() <= tolerance * scale,
        "{what}: got {actual:e}, expected {expected:e} (relative error {:e}, tolerance {tolerance:e})",
        (actual - expected).abs() / scale
    );
}

/// Central-difference step, m. The truncation error h²·f'''/6 and the rounding error ε·|f|/h
/// are both about 1e-10 relative at h = 1e-6 away from the singular ends of the range, so a
/// relative tolerance of 1e-6 cannot be met by a formula that is wrong.
pub const FD_STEP: f64 = 1.0e-6;
pub const FD_TOLERANCE: f64 = 1.0e-6;

/// `f'(y)` by central differences of step [`FD_STEP`].
pub fn central_difference(f: impl Fn(f64) -> f64, y: f64) -> f64 {
    (f(y + FD_STEP) - f(y - FD_STEP)) / (2.0 * FD_STEP)
}

/// A lossless gearbox without viscous damping.
pub fn lossless(motor: Motor) -> Motor {
    Motor {
        eta_forward: 1.0,
        eta_backdrive: 1.0,
        damping: 0.0,
        ..motor
    }
}

/// Every floating-point output of a jump.
pub fn jump_numbers(jump: &Jump) -> [f64; 10] {
    [
        jump.height_m,
        jump.end_time_s,
        jump.end_height_m,
        jump.end_velocity_mps,
        jump.y_min_m,
        jump.slip_time_s,
        jump.knee_stop_time_s,
        jump.thigh_max_time_s,
        jump.shank_min_time_s,
        jump.energy_j,
    ]
}

/// Exact text of a value: serde_json prints every finite f64 so that it reads back to the
/// same bits, so equal strings mean bit-identical records and states.
pub fn exact<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_string(value).expect("records and states serialise")
}

pub fn records(outputs: &[StepOutput]) -> Vec<GenerationRecord> {
    outputs.iter().map(|output| output.record.clone()).collect()
}

/// Every step's output of one whole trial and its final state; `run_trial` runs the trial
/// with the observer it is given.
pub fn trial_outputs(
    run_trial: impl FnOnce(&mut dyn FnMut(&StepOutput, &TrialState)) -> TrialState,
) -> (Vec<StepOutput>, TrialState) {
    let mut outputs = Vec::new();
    let state = run_trial(&mut |output, _| outputs.push(output.clone()));
    (outputs, state)
}

/// `run` (a whole trial) in a pool of `threads` threads: its records, what each generation
/// evaluated and its final state, as exact text.
pub fn exact_in_pool(
    threads: usize,
    run: impl FnOnce() -> (Vec<StepOutput>, TrialState) + Send,
) -> (String, String, String) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let (outputs, state) = run();
        let evaluated: Vec<_> = outputs.iter().map(|o| o.evaluated.clone()).collect();
        (exact(&records(&outputs)), exact(&evaluated), exact(&state))
    })
}

/// Rastrigin, negated: global maximum 0 at the origin, local maxima near every integer point.
pub fn rastrigin(x: &[f64]) -> f64 {
    -(10.0 * x.len() as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
            .sum::<f64>())
}
