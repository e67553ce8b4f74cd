//! Two objectives at once — maximise the fitness, minimise a cost (e.g. the electrical energy
//! of a jump) — with NSGA-II's ranking (Deb et al. 2002): fast non-dominated sorting, then
//! crowding distance within each front. The GA uses the ranking in place of the scalar one
//! ([`rank_order`]); a trial keeps its non-dominated set so far, the [`Front`], in its
//! checkpoint, and reports that set's size and [`hypervolume`] every generation.
//!
//! Every sort here breaks ties by index, so the results do not depend on anything but the
//! inputs' order and bits.

use serde::{Deserialize, Serialize};

use super::{Individual, packed};

/// The most points a trial's [`Front`] keeps: beyond it, the most crowded interior point is
/// dropped first (the two ends are never dropped).
pub const FRONT_CAP: usize = 100;

/// What a two-objective search needs beyond the GA's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParetoSettings {
    /// The hypervolume's reference point, (fitness, cost). Only points with a fitness above
    /// and a cost below it enter the trial's front.
    pub reference: [f64; 2],
}

/// A point of a trial's non-dominated set.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontPoint {
    /// The genome.
    pub genome: Vec<f64>,
    /// Its fitness (maximised).
    pub fitness: f64,
    /// Its cost (minimised).
    pub cost: f64,
    /// The generation that first evaluated it.
    pub generation: u32,
}

/// A trial's non-dominated set of everything it evaluated so far (within the reference
/// point), sorted by cost, at most [`FRONT_CAP`] points; serialised packed like a population.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "FrontForm", into = "FrontForm")]
pub struct Front {
    /// The points, cost ascending (so fitness ascending too).
    pub points: Vec<FrontPoint>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FrontForm {
    #[serde(with = "packed")]
    points: Vec<Individual>,
    generations: Vec<u32>,
}

/// A front point as an evaluated individual (its generation dropped).
impl From<FrontPoint> for Individual {
    fn from(point: FrontPoint) -> Self {
        Individual {
            genome: point.genome,
            fitness: Some(point.fitness),
            cost: Some(point.cost),
        }
    }
}

impl From<Front> for FrontForm {
    fn from(front: Front) -> Self {
        let generations = front.points.iter().map(|p| p.generation).collect();
        let points = front.points.into_iter().map(Individual::from).collect();
        FrontForm {
            points,
            generations,
        }
    }
}

impl From<FrontForm> for Front {
    fn from(form: FrontForm) -> Self {
        // A damaged form (missing values) gives fewer points, never a panic; the worker
        // verifies a checkpoint against its rows before trusting it.
        let points = form
            .points
            .into_iter()
            .zip(form.generations)
            .filter_map(|(individual, generation)| {
                Some(FrontPoint {
                    genome: individual.genome,
                    fitness: individual.fitness?,
                    cost: individual.cost?,
                    generation,
                })
            })
            .collect();
        Front { points }
    }
}

/// `a` dominates `b`: no worse in both objectives, better in one.
fn dominates(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 >= b.0 && a.1 <= b.1 && (a.0 > b.0 || a.1 < b.1)
}

/// An objective pair with NaN made the worst (fitness −∞, cost +∞).
fn sane(fitness: f64, cost: f64) -> (f64, f64) {
    (
        if fitness.is_nan() {
            f64::NEG_INFINITY
        } else {
            fitness
        },
        if cost.is_nan() { f64::INFINITY } else { cost },
    )
}

/// NSGA-II's order of a population: by non-dominated front (the first front first), then
/// by crowding distance (largest first), then by index. Returns the order and each
/// individual's front number (0 for the non-dominated).
pub fn rank_order(fitnesses: &[f64], costs: &[f64]) -> (Vec<usize>, Vec<usize>) {
    let n = fitnesses.len();
    let points: Vec<(f64, f64)> = (0..n).map(|i| sane(fitnesses[i], costs[i])).collect();
    // Fast non-dominated sorting.
    let mut dominated_by = vec![0usize; n];
    let mut dominating: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in 0..n {
            if i != j && dominates(points[i], points[j]) {
                dominating[i].push(j);
                dominated_by[j] += 1;
            }
        }
    }
    let mut front_of = vec![0usize; n];
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by[i] == 0).collect();
    let mut fronts = Vec::new();
    let mut level = 0;
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            front_of[i] = level;
            for &j in &dominating[i] {
                dominated_by[j] -= 1;
                if dominated_by[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        fronts.push(std::mem::replace(&mut current, next));
        level += 1;
    }
    let mut order = Vec::with_capacity(n);
    for front in fronts {
        let distance = crowding(&front.iter().map(|&i| points[i]).collect::<Vec<_>>());
        let mut members: Vec<(usize, f64)> = front.into_iter().zip(distance).collect();
        members.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        order.extend(members.into_iter().map(|(i, _)| i));
    }
    (order, front_of)
}

/// Crowding distance of each point of one front: the ends of each objective get +∞, the
/// others the sum over the objectives of the gap between their neighbours, divided by the
/// objective's range. An objective of no finite positive range adds nothing.
fn crowding(points: &[(f64, f64)]) -> Vec<f64> {
    let n = points.len();
    let mut distance = vec![0.0; n];
    if n <= 2 {
        return vec![f64::INFINITY; n];
    }
    for k in 0..2 {
        let objective = |p: &(f64, f64)| if k == 0 { p.0 } else { p.1 };
        let mut sorted: Vec<usize> = (0..n).collect();
        sorted.sort_by(|&a, &b| {
            objective(&points[a])
                .total_cmp(&objective(&points[b]))
                .then(a.cmp(&b))
        });
        distance[sorted[0]] = f64::INFINITY;
        distance[sorted[n - 1]] = f64::INFINITY;
        let range = objective(&points[sorted[n - 1]]) - objective(&points[sorted[0]]);
        if !(range.is_finite() && range > 0.0) {
            continue;
        }
        for w in sorted.windows(3) {
            let gap = objective(&points[w[2]]) - objective(&points[w[0]]);
            if gap.is_finite() {
                distance[w[1]] += gap / range;
            }
        }
    }
    distance
}

/// The area that `points` (each (fitness, cost), mutually non-dominated, inside the
/// reference) dominate up to `reference`: Σ (c₍ᵢ₊₁₎ − cᵢ)·(fᵢ − f_ref) over the points by
/// ascending cost, with the last c₍ₙ₊₁₎ = c_ref. Units: fitness × cost (m·J for height and
/// energy).
pub fn hypervolume(points: &[(f64, f64)], reference: [f64; 2]) -> f64 {
    let mut inside: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(f, c)| f > reference[0] && c < reference[1])
        .collect();
    inside.sort_by(|a, b| a.1.total_cmp(&b.1).then(b.0.total_cmp(&a.0)));
    let mut area = 0.0;
    let mut best = reference[0];
    for (i, &(f, c)) in inside.iter().enumerate() {
        let next = inside.get(i + 1).map_or(reference[1], |p| p.1);
        best = best.max(f);
        area += (next - c) * (best - reference[0]);
    }
    area
}

impl Front {
    /// The points' (fitness, cost) pairs, in order.
    pub fn objectives(&self) -> Vec<(f64, f64)> {
        self.points.iter().map(|p| (p.fitness, p.cost)).collect()
    }

    /// The hypervolume of the front up to `reference`.
    pub fn hypervolume(&self, reference: [f64; 2]) -> f64 {
        hypervolume(&self.objectives(), reference)
    }

    /// The front after seeing `candidates` (genome, fitness, cost) evaluated in generation
    /// `generation`: the non-dominated set of the old points and the new ones within
    /// `reference`, each genome once (the earliest kept), cost ascending, at most
    /// [`FRONT_CAP`] points.
    pub fn merged<'a>(
        &self,
        candidates: impl IntoIterator<Item = (&'a [f64], f64, f64)>,
        generation: u32,
        reference: [f64; 2],
    ) -> Front {
        let mut all = self.points.clone();
        let mut seen: std::collections::HashSet<Vec<u64>> =
            all.iter().map(|p| bits(&p.genome)).collect();
        for (genome, fitness, cost) in candidates {
            let inside = fitness.is_finite()
                && cost.is_finite()
                && fitness > reference[0]
                && cost < reference[1];
            if inside && seen.insert(bits(genome)) {
                all.push(FrontPoint {
                    genome: genome.to_vec(),
                    fitness,
                    cost,
                    generation,
                });
            }
        }
        let objectives: Vec<(f64, f64)> = all.iter().map(|p| (p.fitness, p.cost)).collect();
        let mut kept: Vec<FrontPoint> = all
            .into_iter()
            .enumerate()
            .filter(|&(i, _)| {
                !objectives
                    .iter()
                    .any(|&other| dominates(other, objectives[i]))
            })
            .map(|(_, p)| p)
            .collect();
        kept.sort_by(|a, b| {
            a.cost
                .total_cmp(&b.cost)
                .then(b.fitness.total_cmp(&a.fitness))
        });
        Front {
            points: thin(kept, FRONT_CAP),
        }
    }

    /// At most `count` of the points: the most crowded interior point dropped first, one at
    /// a time (the first on a tie), the two ends kept.
    pub fn thinned(&self, count: usize) -> Vec<FrontPoint> {
        thin(self.points.clone(), count)
    }
}

/// The merged front of several trials' fronts, each point tagged by its trial: the
/// non-dominated points (fitness up, cost down) by ascending cost; of points with equal
/// objectives the first by trial stays. O(n log n).
pub fn merge_fronts(mut points: Vec<(u32, FrontPoint)>) -> Vec<(u32, FrontPoint)> {
    points.sort_by(|a, b| {
        a.1.cost
            .total_cmp(&b.1.cost)
            .then(b.1.fitness.total_cmp(&a.1.fitness))
            .then(a.0.cmp(&b.0))
    });
    let mut best = f64::NEG_INFINITY;
    points.retain(|(_, p)| {
        let keep = p.fitness > best;
        if keep {
            best = p.fitness;
        }
        keep
    });
    points
}

/// Drop the most crowded interior point of a cost-sorted front until `count` are left.
fn thin(mut points: Vec<FrontPoint>, count: usize) -> Vec<FrontPoint> {
    while points.len() > count.max(2) {
        let objectives: Vec<(f64, f64)> = points.iter().map(|p| (p.fitness, p.cost)).collect();
        let distance = crowding(&objectives);
        let mut victim = 1;
        for i in 1..points.len() - 1 {
            if distance[i] < distance[victim] {
                victim = i;
            }
        }
        points.remove(victim);
    }
    points.truncate(count);
    points
}

fn bits(genome: &[f64]) -> Vec<u64> {
    genome.iter().map(|x| x.to_bits()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranking_puts_the_non_dominated_first_and_the_ends_before_the_middle() {
        // (fitness, cost): 0, 1, 2 are non-dominated; 3 is dominated by 1; 4 by everything.
        let fitness = [1.0, 2.0, 3.0, 1.5, 0.0];
        let cost = [1.0, 2.0, 3.0, 2.5, 9.0];
        let (order, front) = rank_order(&fitness, &cost);
        assert_eq!(front, vec![0, 0, 0, 1, 2]);
        assert_eq!(order, vec![0, 2, 1, 3, 4]);
        // NaN is the worst, never a panic.
        let (order, _) = rank_order(&[f64::NAN, 1.0], &[0.0, f64::NAN]);
        assert_eq!(order.len(), 2);
    }

    #[test]
    fn hypervolume_of_a_staircase() {
        let reference = [0.0, 10.0];
        assert_eq!(hypervolume(&[], reference), 0.0);
        assert_eq!(hypervolume(&[(1.0, 4.0)], reference), 6.0);
        // (1, 2) and (3, 6): 1·(6 − 2) + 3·(10 − 6) = 16.
        assert_eq!(hypervolume(&[(3.0, 6.0), (1.0, 2.0)], reference), 16.0);
        // Points outside the reference add nothing.
        assert_eq!(
            hypervolume(&[(1.0, 4.0), (-1.0, 1.0), (5.0, 11.0)], reference),
            6.0
        );
    }

    #[test]
    fn merging_keeps_the_non_dominated_within_the_reference_and_thins_to_the_cap() {
        let reference = [0.0, 100.0];
        let genomes: Vec<Vec<f64>> = (0..300).map(|i| vec![f64::from(i)]).collect();
        // A convex front f = √c, plus dominated and outside points.
        let candidates = genomes.iter().enumerate().map(|(i, g)| {
            let c = i as f64 * 0.3;
            let f = if i % 3 == 0 { c.sqrt() } else { c.sqrt() * 0.5 };
            (g.as_slice(), f, c)
        });
        let front = Front::default().merged(candidates, 4, reference);
        assert_eq!(front.points.len(), FRONT_CAP);
        for a in &front.points {
            assert!(a.cost < 100.0 && a.fitness > 0.0 && a.generation == 4);
            for b in &front.points {
                assert!(!dominates((a.fitness, a.cost), (b.fitness, b.cost)));
            }
        }
        // 101 non-dominated (genomes 1, 2 and every third from 3 to 297), thinned to 100; the
        // ends survive.
        assert_eq!(front.points[0].genome, vec![1.0]);
        assert_eq!(front.points[FRONT_CAP - 1].genome, vec![297.0]);
        // A known genome is not added twice; a round trip through JSON is exact.
        let again = front.merged(
            front
                .points
                .iter()
                .map(|p| (p.genome.as_slice(), p.fitness, p.cost)),
            5,
            reference,
        );
        assert_eq!(again, front);
        let json = serde_json::to_string(&front).unwrap();
        let back: Front = serde_json::from_str(&json).unwrap();
        assert_eq!(back, front);
    }
}
