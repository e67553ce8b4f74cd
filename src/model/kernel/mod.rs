//! The stance's Euler loop (`docs/model.md`, "Dynamics" and "One jump"), written once over
//! [`Real`](super::lanes::Real) lanes.
//!
//! With `V = f64` it simulates one jump (and can record it); with four AVX2 lanes it simulates
//! four jumps in lock-step (eight, as two groups of four, for some kinds: [`run_avx2`]), and a
//! lane whose jump ends is refilled with the next leg of the batch, so the lanes stay busy
//! until the batch runs dry. Branches become per-lane masks and selects; the rare events (a
//! current step, the end of a jump) leave the vector path for a scalar one. Every lane
//! computes exactly the operations the scalar loop computes, so a jump gives the same bits in
//! any lane width (tests/model/model_reference.rs checks it).
//!
//! By concern, each file importing only those above it:
//! - `layout`: a struct of lanes and its columns in memory ([`lane_struct!`]);
//! - `drive`: a motor with its gearbox ([`Drive`]): the voltage limit and the SEA's rotor;
//! - `prepared`: what the kernel keeps of a leg ([`Prepared`]: [`Consts`], the initial
//!   [`State`], the drives and the profiles);
//! - `refill`: which leg each lane simulates, the refill of a lane and the end of a jump;
//! - `step`: the loop itself ([`run`], [`run_from`]) and the pose of each kind ([`links`]);
//! - `dispatch`: the vector entry points, compiled with their target features.
//!
//! Inside the loop the helpers are functions (`#[inline(always)]`) or macros, never
//! closures: a closure is compiled without the kernel's target features, and its intrinsics
//! would become calls.

#[cfg(target_arch = "x86_64")]
mod dispatch;
mod drive;
mod layout;
mod prepared;
mod refill;
mod step;

#[cfg(target_arch = "x86_64")]
pub(super) use dispatch::{run_avx2, run_avx512};
pub(super) use drive::Drive;
pub(super) use prepared::{Consts, Prepared, State};
pub(super) use step::{links, run};
