//! A Pareto search's merged front, in one place for `evojump run` and the API: the trials'
//! fronts merged into one non-dominated set (cost ascending), each point decoded and
//! simulated.

use super::{Evaluation, GeneValue, Problem};
use crate::ga::{FrontPoint, hypervolume, merge_fronts};
use crate::model::GenomeError;

/// One point of the merged front, simulated.
#[derive(Debug, Clone)]
pub struct MergedPoint {
    /// The trial whose front held it.
    pub trial: u32,
    /// The point as the trial's front keeps it.
    pub point: FrontPoint,
    /// The genome, decoded with units.
    pub genome: Vec<GeneValue>,
    /// Its jump, or why the genome does not simulate.
    pub evaluation: Result<Evaluation, GenomeError>,
}

/// The merged front of `fronts` (each point tagged with its trial), every point simulated
/// with `problem`.
pub fn merged_front(problem: &Problem, fronts: Vec<(u32, FrontPoint)>) -> Vec<MergedPoint> {
    merge_fronts(fronts)
        .into_iter()
        .map(|(trial, point)| MergedPoint {
            trial,
            genome: problem.describe(&point.genome),
            evaluation: problem.evaluate(&point.genome),
            point,
        })
        .collect()
}

/// The hypervolume of a merged front above `reference` (fitness, cost).
pub fn front_hypervolume(front: &[MergedPoint], reference: [f64; 2]) -> f64 {
    let objectives: Vec<(f64, f64)> = front
        .iter()
        .map(|p| (p.point.fitness, p.point.cost))
        .collect();
    hypervolume(&objectives, reference)
}
