//! The columns of a recorded trajectory, in the order every output uses (the CLI's CSV, the
//! API's arrays): one list, kept next to [`Sample`], so callers above need not share it.

use super::jump::Sample;

/// The column names of a trajectory, in order (SI units, radians).
pub const TRAJECTORY_COLUMNS: [&str; 15] = [
    "t", "y", "y_dot", "theta_t", "theta_s", "theta_k", "theta_h", "tau_t", "tau_s", "f_x", "f_y",
    "i_h_cmd", "i_h", "i_k_cmd", "i_k",
];

/// One sample as a row, in [`TRAJECTORY_COLUMNS`] order.
pub fn trajectory_row(s: &Sample) -> [f64; 15] {
    [
        s.t, s.y, s.y_dot, s.theta_t, s.theta_s, s.theta_k, s.theta_h, s.tau_t, s.tau_s, s.f_x,
        s.f_y, s.i_h_cmd, s.i_h, s.i_k_cmd, s.i_k,
    ]
}
