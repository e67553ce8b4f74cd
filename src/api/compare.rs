//! The statistics of `GET /compare`, a pure function of what was read: per job the trial
//! bests' summary, the median convergence curve with its IQR, the evaluations its trials took
//! to reach a common target, and a Mann–Whitney U test for every pair of jobs.

use std::collections::BTreeMap;

use super::error::ApiError;
use super::views::{CompareJob, ComparePair, CompareView, ConvergencePoint, Reach};
use crate::problem::Objective;
use crate::stats;
use crate::store::{JobRow, Series};

/// What was read of one compared job.
#[derive(Debug)]
pub(crate) struct JobReads {
    /// The job's row.
    pub job: JobRow,
    /// Its optimiser's name.
    pub optimiser: String,
    /// Each trial's best of the metric (trials that have one).
    pub trial_bests: Vec<f64>,
    /// Sampled generations of every trial: (trial, generation, evaluations, best of the
    /// metric in that generation).
    pub series: Vec<(u32, u32, u64, f64)>,
}

/// What the jobs compare by: Pareto jobs of one objective and reference point by
/// hypervolume, any other mix by the best fitness; Pareto jobs that differ are refused.
pub(crate) fn metric(objectives: &[Objective]) -> Result<Series, ApiError> {
    match objectives.first() {
        Some(first @ Objective::Pareto { .. }) if objectives.iter().all(|o| o == first) => {
            Ok(Series::Hypervolume)
        }
        _ if objectives.iter().all(|o| o.pareto().is_some()) => Err(ApiError::invalid(
            "jobs",
            "these Pareto jobs differ in their objectives or reference point: their \
             hypervolumes do not compare",
        )),
        _ => Ok(Series::BestFitness),
    }
}

/// The comparison of `jobs` (in the order asked) by `metric`; `reach` counts the
/// evaluations to `fraction` of the best trial best over the jobs.
pub(crate) fn compare(metric: Series, jobs: Vec<JobReads>, fraction: f64) -> CompareView {
    let mut compared = Vec::with_capacity(jobs.len());
    let mut curves = Vec::with_capacity(jobs.len());
    for reads in jobs {
        let trial_curves = trial_curves(&reads.series);
        compared.push(CompareJob {
            id: reads.job.id,
            name: reads.job.name,
            summary: reads.job.summary,
            status: reads.job.status,
            best: reads.trial_bests.iter().copied().reduce(f64::max),
            stats: stats::summary(&reads.trial_bests),
            trial_bests: reads.trial_bests,
            optimiser: reads.optimiser,
            convergence: convergence(&trial_curves),
            reach: Reach {
                trials_reached: 0,
                trials: 0,
                evaluations: None,
            },
        });
        curves.push(trial_curves);
    }
    let target = compared
        .iter()
        .filter_map(|job| job.best)
        .reduce(f64::max)
        .map(|best| fraction * best);
    for (job, trial_curves) in compared.iter_mut().zip(&curves) {
        let reached: Vec<f64> = trial_curves
            .iter()
            .filter_map(|curve| stats::evaluations_to_reach(curve, target?))
            .map(|evaluations| evaluations as f64)
            .collect();
        job.reach = Reach {
            trials_reached: reached.len(),
            trials: trial_curves.len(),
            evaluations: stats::summary(&reached),
        };
    }
    let mut pairs = Vec::new();
    for (i, a) in compared.iter().enumerate() {
        for b in &compared[i + 1..] {
            pairs.push(ComparePair {
                a: a.id,
                b: b.id,
                mann_whitney: stats::mann_whitney(&a.trial_bests, &b.trial_bests),
            });
        }
    }
    CompareView {
        metric: match metric {
            Series::BestFitness => "best_fitness",
            Series::Hypervolume => "hypervolume",
        }
        .to_string(),
        jobs: compared,
        fraction,
        target,
        pairs,
    }
}

/// Each trial's curve of (generation, evaluations, best so far) over its samples.
fn trial_curves(series: &[(u32, u32, u64, f64)]) -> Vec<Vec<(u32, u64, f64)>> {
    let mut by_trial: BTreeMap<u32, Vec<(u32, u64, f64)>> = BTreeMap::new();
    for &(trial, generation, evaluations, best) in series {
        by_trial
            .entry(trial)
            .or_default()
            .push((generation, evaluations, best));
    }
    by_trial
        .into_values()
        .map(|mut rows| {
            rows.sort_by_key(|&(generation, _, _)| generation);
            stats::best_so_far(&rows)
        })
        .collect()
}

/// The median (with IQR) of the trials' best so far per generation, with the median
/// evaluations run by then.
fn convergence(trial_curves: &[Vec<(u32, u64, f64)>]) -> Vec<ConvergencePoint> {
    let mut by_generation: BTreeMap<u32, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for &(generation, evaluations, best) in trial_curves.iter().flatten() {
        let (bests, counts) = by_generation.entry(generation).or_default();
        bests.push(best);
        counts.push(evaluations as f64);
    }
    by_generation
        .into_iter()
        .filter_map(|(generation, (values, evaluations))| {
            let s = stats::summary(&values)?;
            Some(ConvergencePoint {
                generation,
                evaluations: stats::quantile(&evaluations, 0.5)?,
                median: s.median,
                q1: s.q1,
                q3: s.q3,
                trials: s.count,
            })
        })
        .collect()
}
