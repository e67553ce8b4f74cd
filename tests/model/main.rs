//! The pure tests: the model's physics and reference values, the optimisers on test
//! functions, the problem layer and job specs. No database, no server, no HTTP; one process
//! runs them all, so none of them may change process-wide state (`model::set_lanes`,
//! environment variables, the current directory).

#[path = "../support/mod.rs"]
mod support;

mod ga;
mod model_physics;
mod model_props;
mod model_reference;
mod model_robot;
mod optim;
mod paper_fit;
mod problem;
mod robot_spec;
