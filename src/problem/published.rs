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

/// A published genome on a named robot: the robot's rigid-hip gear ratio replaces the
/// prototype's n_h = 33 in the ρ = 0 genomes (the Table VI genome sets its own n_h).
pub fn genome_with_n_h(name: &str, rigid_hip_n_h: f64) -> Option<Genome> {
    let mut genome = genome(name)?;
    if genome.rho == 0 {
        genome.n_h = rigid_hip_n_h;
    }
    Some(genome)
}

/// What the paper reports for one of its results; `None` where it prints nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reported {
    /// Where: `Table III`, `Sec. IV, Eliminating Slip`, ….
    pub source: &'static str,
    /// Body height at the top of flight, m.
    pub height: Option<f64>,
    /// Fraction of the stance the foot would slip.
    pub slip_fraction: Option<f64>,
    /// Energy used, J.
    pub energy: Option<f64>,
    /// The jump mode the paper names (free text: `countermovement or catapult`).
    pub mode: Option<&'static str>,
}

/// What the paper reports for a published genome (by [`NAMES`]).
pub fn reported_genome(name: &str) -> Option<Reported> {
    let reported = match name {
        "crouch" => Reported {
            source: "Table III",
            height: Some(0.6756),
            slip_fraction: Some(0.675),
            energy: None,
            mode: Some("crouch"),
        },
        "cmj" => Reported {
            source: "Table IV",
            height: Some(0.7587),
            slip_fraction: Some(0.580),
            energy: Some(32.25),
            mode: Some("countermovement"),
        },
        "catapult" => Reported {
            source: "Table IV",
            height: Some(0.7576),
            slip_fraction: Some(0.956),
            energy: Some(37.32),
            mode: Some("catapult"),
        },
        "sea" => Reported {
            source: "Table VI",
            height: Some(1.1325),
            slip_fraction: Some(0.0),
            energy: None,
            mode: None,
        },
        _ => return None,
    };
    Some(reported)
}

/// What the paper reports for the search of a preset (by [`super::Preset::name`]).
pub fn reported_search(preset: &str) -> Option<Reported> {
    let reported = match preset {
        "crouch" => Reported {
            source: "Table III (φ1)",
            ..reported_genome("crouch")?
        },
        "profile1" => Reported {
            source: "Table IV (φ2)",
            mode: Some("countermovement or catapult"),
            ..reported_genome("cmj")?
        },
        "profile1-noslip" => Reported {
            source: "Sec. IV, Eliminating Slip (φ2 + x_f0)",
            height: None,
            slip_fraction: Some(0.0427),
            energy: None,
            mode: Some("countermovement"),
        },
        "profile4-noslip" => Reported {
            source: "Sec. IV, Eliminating Slip (n = 4)",
            height: None,
            slip_fraction: Some(0.0),
            energy: None,
            mode: None,
        },
        "actuator" => Reported {
            source: "Table VI (φ5)",
            ..reported_genome("sea")?
        },
        _ => return None,
    };
    Some(reported)
}
