//! The genomes the paper publishes (Tables III, IV, VI), as `evojump simulate --preset` runs them.

use crate::model::Genome;

/// Names of the published genomes, in paper order.
pub const NAMES: [&str; 4] = ["crouch", "cmj", "catapult", "sea"];

/// A published genome by name: `crouch` (Table III), `cmj` and `catapult` (Table IV), `sea`
/// (Table VI).
pub fn genome(name: &str) -> Option<Genome> {
    let genome = match name {
        "crouch" => Genome {
            i_h: Some(vec![-7.5]),
            i_k: Some(vec![12.0]),
            ..Genome::prototype(0.119)
        },
        "cmj" => Genome {
            i_h: Some(vec![-0.06, -7.5]),
            t_h: vec![0.165],
            i_k: Some(vec![-0.04, 12.0]),
            t_k: vec![0.175],
            ..Genome::prototype(0.267)
        },
        "catapult" => Genome {
            i_h: Some(vec![1.47, -7.5]),
            t_h: vec![0.099],
            i_k: Some(vec![9.77, 12.0]),
            t_k: vec![0.103],
            ..Genome::prototype(0.127)
        },
        "sea" => Genome {
            rho: 1,
            n_h: 77.62,
            n_k: 77.51,
            k_t: 54.54,
            k_s: 54.74,
            ..Genome::prototype(0.120)
        },
        _ => return None,
    };
    Some(genome)
}
