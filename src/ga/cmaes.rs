//! CMA-ES (Hansen's tutorial, "The CMA Evolution Strategy", 2016: weighted recombination,
//! cumulative step-size adaptation, rank-one and rank-μ covariance updates), optionally with
//! IPOP restarts (Auger & Hansen 2005: on a stop criterion, restart from a uniform random
//! mean with the population doubled).
//!
//! The search runs in the box normalised to [0, 1] per gene. Bounds: a sampled point
//! outside the box is *mirrored* back in ([`mirror`]) and the mirrored point is the one
//! evaluated and used in the update (y = (x' − m)/σ), so the distribution learns only from
//! points it can evaluate. An integer gene (ρ) is rounded when decoded, not in the search,
//! with a *margin* (Hamano et al., "CMA-ES with Margin", GECCO 2022, in its mean-correction
//! form): after each update the mean of an integer coordinate is moved, if needed, so that
//! the marginal distribution keeps a probability of at least α = 1/(n·λ) of rounding to the
//! neighbouring integer — without it a run that has settled on ρ = 0 never samples ρ = 1.
//!
//! One generation evaluates `population` (= the first run's λ) offspring. An IPOP run with
//! λ = 2^r·population spans 2^r generations per CMA iteration: the offspring are drawn in
//! chunks from the trial's stream, their fitnesses collected, and the update happens when
//! the last chunk is evaluated. The update draws the iteration's offspring again from the
//! stream position where the iteration began (kept in the state), so a checkpoint holds the
//! distribution and the fitnesses, not the offspring. The covariance is decomposed by
//! nalgebra's symmetric eigensolver (deterministic for the same input); every other
//! operation sums in a fixed order, without fused multiply-add.

use nalgebra::DMatrix;
use nalgebra::linalg::SymmetricEigen;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::evaluate::{evaluate, scored, summarise};
use super::normalised::{decode, mirror, uniform_point};
use super::settings::{SettingsError, check_budget, check_genes};
use super::{
    Best, Fitness, GeneBounds, GenerationRecord, Individual, Mode, SearchState, StepOutput,
    TrialState, operators, trial_rng,
};

/// What CMA-ES does when a run stops making progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Restarts {
    /// One run for the whole trial.
    None,
    /// IPOP: restart from a new random mean with twice the population.
    Ipop,
}

impl Restarts {
    /// The name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Restarts::None => "none",
            Restarts::Ipop => "ipop",
        }
    }
}

/// The settings of CMA-ES.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CmaesSettings {
    /// Offspring per generation, and λ of the first run (4–10 000; default 150).
    pub population: u32,
    /// Generations per trial (1–10 000; default 200).
    pub generations: u32,
    /// Initial step size σ₀ as a fraction of each gene's range, in (0, 1] (default 0.3).
    pub sigma0: f64,
    /// Restart strategy (default `ipop`).
    pub restarts: Restarts,
}

impl Default for CmaesSettings {
    /// The paper's budget (150 × 200) with σ₀ = 0.3 of the range and IPOP restarts.
    fn default() -> Self {
        CmaesSettings {
            population: 150,
            generations: 200,
            sigma0: 0.3,
            restarts: Restarts::Ipop,
        }
    }
}

impl CmaesSettings {
    /// Check every bound; the error names the field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        check_budget(self.population, self.generations, "CMA-ES")?;
        if !(self.sigma0 > 0.0 && self.sigma0 <= 1.0) {
            return Err(SettingsError::new(
                "sigma0",
                format!("must be in (0, 1], got {}", self.sigma0),
            ));
        }
        Ok(())
    }
}

/// The largest population an IPOP restart doubles to: 64 times the first (6 restarts that
/// double; later restarts keep it), which bounds the checkpoint.
const MAX_DOUBLINGS: u32 = 6;

/// A run stops (and IPOP restarts) when σ·√max(C_ii) falls below this (normalised units).
const TOL_X: f64 = 1e-12;
/// … or when the best fitness of the last iterations and the current iteration's fitnesses
/// span less than this.
const TOL_FUN: f64 = 1e-12;
/// … or when the condition number of C exceeds this.
const MAX_CONDITION: f64 = 1e14;

/// CMA-ES's part of a [`TrialState`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesState {
    /// Distribution mean m (normalised coordinates).
    pub mean: Vec<f64>,
    /// Step size σ (fraction of the range).
    pub sigma: f64,
    /// Covariance C, row-major n × n.
    pub cov: Vec<f64>,
    /// Evolution path of σ, p_σ.
    pub path_sigma: Vec<f64>,
    /// Evolution path of C, p_c.
    pub path_c: Vec<f64>,
    /// Offspring per iteration of the current run, λ.
    pub lambda: u32,
    /// Restarts so far.
    pub restarts: u32,
    /// Completed iterations of the current run.
    pub iteration: u64,
    /// The trial's stream where this iteration's offspring began: the update draws them again.
    pub iteration_rng: ChaCha8Rng,
    /// Fitnesses of this iteration's offspring evaluated so far, in draw order.
    pub fitness: Vec<f64>,
    /// Best fitness of each of the last iterations of this run (for the stop criterion).
    pub history: Vec<f64>,
}

/// The eigendecomposition C = B·diag(D²)·Bᵀ used to sample.
struct Eigen {
    /// Eigenvectors as columns.
    basis: DMatrix<f64>,
    /// Square roots of the eigenvalues.
    scales: Vec<f64>,
}

// Matrix arithmetic indexes by (i, j) as the equations do.
#[allow(clippy::needless_range_loop)]
impl Eigen {
    fn of(cov: &[f64], n: usize) -> Option<Eigen> {
        if cov.len() != n * n || !cov.iter().all(|c| c.is_finite()) {
            return None;
        }
        // Symmetrise exactly: (C + Cᵀ)/2 entry by entry.
        let matrix = DMatrix::from_fn(n, n, |i, j| 0.5 * (cov[i * n + j] + cov[j * n + i]));
        let eigen = SymmetricEigen::try_new(matrix, f64::EPSILON, 10_000)?;
        let scales = eigen
            .eigenvalues
            .iter()
            .map(|&v| v.max(1e-300).sqrt())
            .collect::<Vec<_>>();
        if !scales.iter().all(|s| s.is_finite())
            || !eigen.eigenvectors.iter().all(|b| b.is_finite())
        {
            return None;
        }
        Some(Eigen {
            basis: eigen.eigenvectors,
            scales,
        })
    }

    /// The axis ratio √(λ_max/λ_min) of C.
    fn axis_ratio(&self) -> f64 {
        let max = self.scales.iter().copied().fold(0.0, f64::max);
        let min = self.scales.iter().copied().fold(f64::INFINITY, f64::min);
        max / min
    }

    /// B·(D ∘ z).
    fn transform(&self, z: &[f64]) -> Vec<f64> {
        let n = z.len();
        (0..n)
            .map(|i| {
                let mut sum = 0.0;
                for j in 0..n {
                    sum += self.basis[(i, j)] * (self.scales[j] * z[j]);
                }
                sum
            })
            .collect()
    }

    /// C^(−1/2)·y = B·D⁻¹·Bᵀ·y.
    fn inverse_sqrt(&self, y: &[f64]) -> Vec<f64> {
        let n = y.len();
        let projected: Vec<f64> = (0..n)
            .map(|j| {
                let mut sum = 0.0;
                for i in 0..n {
                    sum += self.basis[(i, j)] * y[i];
                }
                sum / self.scales[j]
            })
            .collect();
        (0..n)
            .map(|i| {
                let mut sum = 0.0;
                for j in 0..n {
                    sum += self.basis[(i, j)] * projected[j];
                }
                sum
            })
            .collect()
    }
}

/// The strategy parameters of a run with λ offspring in n dimensions (Hansen's defaults).
struct Parameters {
    mu: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
}

impl Parameters {
    fn new(n: usize, lambda: usize) -> Parameters {
        let nf = n as f64;
        let mu = (lambda / 2).max(1);
        let raw: Vec<f64> = (0..mu)
            .map(|i| (mu as f64 + 0.5).ln() - ((i + 1) as f64).ln())
            .collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3) * (nf + 1.3) + mu_eff);
        let c_mu = (1.0 - c_1)
            .min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0) * (nf + 2.0) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Parameters {
            mu,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
        }
    }
}

/// CMA-ES over a box of genes.
#[derive(Debug, Clone)]
pub struct Cmaes {
    settings: CmaesSettings,
    genes: Vec<GeneBounds>,
    parallel: bool,
}

impl Cmaes {
    /// CMA-ES with validated `settings` over `genes`.
    pub fn new(settings: CmaesSettings, genes: Vec<GeneBounds>) -> Result<Cmaes, SettingsError> {
        settings.validate()?;
        check_genes(&genes)?;
        Ok(Cmaes {
            settings,
            genes,
            parallel: true,
        })
    }

    /// The same CMA-ES evaluating offspring on the calling thread (same results).
    pub fn sequential(mut self) -> Cmaes {
        self.parallel = false;
        self
    }

    /// The settings.
    pub fn settings(&self) -> &CmaesSettings {
        &self.settings
    }

    /// The gene box.
    pub fn genes(&self) -> &[GeneBounds] {
        &self.genes
    }

    /// A new run with λ offspring: a uniform random mean, σ₀, C = I.
    fn run(&self, lambda: u32, restarts: u32, rng: &mut ChaCha8Rng) -> CmaesState {
        let n = self.genes.len();
        let mean = uniform_point(n, rng);
        let mut cov = vec![0.0; n * n];
        for i in 0..n {
            cov[i * n + i] = 1.0;
        }
        CmaesState {
            mean,
            sigma: self.settings.sigma0,
            cov,
            path_sigma: vec![0.0; n],
            path_c: vec![0.0; n],
            lambda,
            restarts,
            iteration: 0,
            iteration_rng: rng.clone(),
            fitness: Vec::new(),
            history: Vec::new(),
        }
    }

    /// Trial `trial`'s start: the first run and its first chunk of offspring.
    pub fn start(&self, seed: u64, trial: u32) -> TrialState {
        let mut rng = trial_rng(seed, trial);
        let run = self.run(self.settings.population, 0, &mut rng);
        let mut state = TrialState {
            generation: 0,
            population: Vec::new(),
            rng,
            evaluations: 0,
            best: None,
            mode: None,
            sigma: run.sigma,
            search: None,
            front: None,
        };
        let eigen = Eigen::of(&run.cov, self.genes.len());
        state.population = self.chunk(&run, eigen.as_ref(), &mut state.rng);
        state.search = Some(SearchState::Cmaes(Box::new(run)));
        state
    }

    /// `count` offspring of the run's distribution: mirrored normalised points.
    fn sample(
        &self,
        run: &CmaesState,
        eigen: Option<&Eigen>,
        count: usize,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Vec<f64>> {
        let n = self.genes.len();
        (0..count)
            .map(|_| {
                let z: Vec<f64> = (0..n).map(|_| StandardNormal.sample(rng)).collect();
                let y = match eigen {
                    Some(eigen) => eigen.transform(&z),
                    None => z,
                };
                run.mean
                    .iter()
                    .zip(&y)
                    .map(|(m, y)| mirror(m + run.sigma * y))
                    .collect()
            })
            .collect()
    }

    /// The next generation's offspring, decoded.
    fn chunk(
        &self,
        run: &CmaesState,
        eigen: Option<&Eigen>,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Individual> {
        self.sample(run, eigen, self.settings.population as usize, rng)
            .into_iter()
            .map(|x| Individual {
                genome: decode(&self.genes, &x),
                fitness: None,
                cost: None,
            })
            .collect()
    }

    /// Evaluate this generation's offspring; after the iteration's last chunk, update the
    /// distribution (and restart if a stop criterion holds and restarts are on); record the
    /// generation and draw the next chunk. A state without CMA-ES's part (a damaged
    /// checkpoint) is recorded and then continues with a new run.
    pub fn step<F>(&self, state: &mut TrialState, fitness: &F) -> StepOutput
    where
        F: Fitness + ?Sized,
    {
        let k = state.generation;
        let n = self.genes.len();
        state.evaluations += evaluate(&mut state.population, fitness, self.parallel);
        let (scores, evaluated) = scored(&state.population);
        let mut restarted = false;
        let mut run = match state.search.take() {
            Some(SearchState::Cmaes(run)) if run.mean.len() == n && run.cov.len() == n * n => {
                let mut run = *run;
                run.fitness.extend_from_slice(&scores);
                run
            }
            _ => {
                restarted = true;
                self.run(self.settings.population, 0, &mut state.rng)
            }
        };
        if run.fitness.len() >= run.lambda as usize {
            let stop = self.tell(&mut run);
            run.iteration_rng = state.rng.clone();
            run.fitness.clear();
            if stop {
                match self.settings.restarts {
                    Restarts::Ipop => {
                        let largest = self.settings.population << MAX_DOUBLINGS;
                        let lambda = if run.lambda < largest {
                            run.lambda * 2
                        } else {
                            run.lambda
                        };
                        run = self.run(lambda, run.restarts + 1, &mut state.rng);
                        restarted = true;
                    }
                    Restarts::None => {
                        if Eigen::of(&run.cov, n).is_none() || !run.sigma.is_finite() {
                            // Numerical breakdown: keep the mean, start the rest afresh.
                            let mut fresh = self.run(run.lambda, run.restarts, &mut state.rng);
                            fresh.mean = run.mean.clone();
                            run = fresh;
                        }
                    }
                }
            }
        }

        let (best_index, best_fitness, mean_fitness, worst_fitness) = summarise(&scores);
        let best_genome = state
            .population
            .get(best_index)
            .map(|i| i.genome.clone())
            .unwrap_or_default();
        if !best_genome.is_empty() && state.best.as_ref().is_none_or(|b| best_fitness > b.fitness) {
            state.best = Some(Best {
                genome: best_genome.clone(),
                fitness: best_fitness,
                generation: k,
            });
        }
        let diversity = operators::diversity(&state.population, &self.genes);

        let eigen = Eigen::of(&run.cov, n);
        let axis_ratio = eigen.as_ref().map_or(1.0, Eigen::axis_ratio);
        state.population = self.chunk(&run, eigen.as_ref(), &mut state.rng);
        state.generation = k + 1;
        state.sigma = run.sigma;
        let record = GenerationRecord {
            generation: k,
            best_fitness,
            mean_fitness,
            worst_fitness,
            diversity,
            mode: if restarted {
                Mode::Explore
            } else {
                Mode::Exploit
            },
            p_c: axis_ratio,
            p_m: f64::from(run.lambda),
            sigma: run.sigma,
            best_genome,
            evaluations: state.evaluations,
            front_size: None,
            hypervolume: None,
        };
        state.search = Some(SearchState::Cmaes(Box::new(run)));
        StepOutput {
            record,
            evaluated,
            front: None,
        }
    }

    /// The margin of integer genes: move the mean of each integer coordinate towards the
    /// nearest rounding threshold until the marginal N(m_j, σ²·C_jj) puts at least
    /// α = 1/(n·λ) beyond it.
    fn margin(&self, run: &mut CmaesState, lambda: usize) {
        let n = self.genes.len();
        let alpha = 1.0 / (n as f64 * lambda as f64);
        let z = upper_normal_quantile(alpha);
        for (j, gene) in self.genes.iter().enumerate() {
            if !gene.integer || gene.width() <= 0.0 {
                continue;
            }
            let spread = run.sigma * run.cov[j * n + j].max(0.0).sqrt();
            if !(spread.is_finite() && spread > 0.0) {
                continue;
            }
            // The rounding threshold (k ± ½) to the nearest other integer, normalised.
            let rounded = gene.clamp(gene.lo + run.mean[j] * gene.width());
            let mean = run.mean[j];
            let normalised = |x: f64| (x - gene.lo) / gene.width();
            let below = (rounded - 1.0 >= gene.lo).then(|| normalised(rounded - 0.5));
            let above = (rounded + 1.0 <= gene.hi).then(|| normalised(rounded + 0.5));
            let threshold = match (below, above) {
                (Some(b), Some(a)) => {
                    if mean - b <= a - mean {
                        b
                    } else {
                        a
                    }
                }
                (Some(b), None) => b,
                (None, Some(a)) => a,
                (None, None) => continue,
            };
            let reach = z * spread;
            if mean < threshold && threshold - mean > reach {
                run.mean[j] = threshold - reach;
            } else if mean >= threshold && mean - threshold > reach {
                run.mean[j] = threshold + reach;
            }
        }
    }

    /// The update of one completed iteration (Hansen 2016, Eq. 39–47); true if the run
    /// should stop. (Vectors are indexed by coordinate j, as in the equations.)
    #[allow(clippy::needless_range_loop)]
    fn tell(&self, run: &mut CmaesState) -> bool {
        let n = self.genes.len();
        let lambda = run.lambda as usize;
        let p = Parameters::new(n, lambda);
        let eigen = Eigen::of(&run.cov, n);
        let mut replay = run.iteration_rng.clone();
        let offspring = self.sample(run, eigen.as_ref(), lambda, &mut replay);
        let fitness = &run.fitness[..lambda];
        let mut order: Vec<usize> = (0..lambda).collect();
        order.sort_by(|&a, &b| fitness[b].total_cmp(&fitness[a]));

        let sigma = run.sigma;
        let steps: Vec<Vec<f64>> = order[..p.mu]
            .iter()
            .map(|&i| {
                offspring[i]
                    .iter()
                    .zip(&run.mean)
                    .map(|(x, m)| (x - m) / sigma)
                    .collect()
            })
            .collect();
        let mut y_w = vec![0.0; n];
        for (w, y) in p.weights.iter().zip(&steps) {
            for j in 0..n {
                y_w[j] += w * y[j];
            }
        }
        for j in 0..n {
            run.mean[j] = mirror(run.mean[j] + sigma * y_w[j]);
        }

        let whitened = match &eigen {
            Some(eigen) => eigen.inverse_sqrt(&y_w),
            None => y_w.clone(),
        };
        let scale_sigma = (p.c_sigma * (2.0 - p.c_sigma) * p.mu_eff).sqrt();
        for j in 0..n {
            run.path_sigma[j] = (1.0 - p.c_sigma) * run.path_sigma[j] + scale_sigma * whitened[j];
        }
        let norm_sigma = run.path_sigma.iter().map(|v| v * v).sum::<f64>().sqrt();
        let generations_done = (run.iteration + 1).min(1 << 20) as i32;
        let correction = (1.0 - (1.0 - p.c_sigma).powi(2 * generations_done)).sqrt();
        let h_sigma = norm_sigma / correction / p.chi_n < 1.4 + 2.0 / (n as f64 + 1.0);
        let h = if h_sigma { 1.0 } else { 0.0 };
        let scale_c = (p.c_c * (2.0 - p.c_c) * p.mu_eff).sqrt();
        for j in 0..n {
            run.path_c[j] = (1.0 - p.c_c) * run.path_c[j] + h * scale_c * y_w[j];
        }
        let keep = 1.0 - p.c_1 - p.c_mu + (1.0 - h) * p.c_1 * p.c_c * (2.0 - p.c_c);
        for i in 0..n {
            for j in 0..n {
                let mut rank_mu = 0.0;
                for (w, y) in p.weights.iter().zip(&steps) {
                    rank_mu += w * (y[i] * y[j]);
                }
                run.cov[i * n + j] = keep * run.cov[i * n + j]
                    + p.c_1 * (run.path_c[i] * run.path_c[j])
                    + p.c_mu * rank_mu;
            }
        }
        run.sigma *= ((p.c_sigma / p.d_sigma) * (norm_sigma / p.chi_n - 1.0)).exp();
        // Flat fitness: the best and the ⌈0.1 + λ/4⌉-th are equal: widen the search.
        let quarter = ((0.1 + lambda as f64 / 4.0).ceil() as usize).min(lambda - 1);
        let best = fitness[order[0]];
        if best == fitness[order[quarter]] {
            run.sigma *= (0.2 + p.c_sigma / p.d_sigma).exp();
        }
        run.sigma = run.sigma.min(10.0);
        run.iteration += 1;
        let worst = fitness[order[lambda - 1]];
        self.margin(run, lambda);
        let spread = if best == worst { 0.0 } else { best - worst };
        let window = 10 + (30 * n).div_ceil(lambda);
        run.history.push(best);
        if run.history.len() > window {
            run.history.remove(0);
        }
        let history_max = run
            .history
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let history_min = run.history.iter().copied().fold(f64::INFINITY, f64::min);
        let history_spread = if history_max == history_min {
            0.0
        } else {
            history_max - history_min
        };
        let flat = run.history.len() == window && history_spread < TOL_FUN && spread < TOL_FUN;
        let stagnant = run.history.len() == window && history_spread < TOL_FUN;
        let max_variance = (0..n).map(|i| run.cov[i * n + i]).fold(0.0, f64::max);
        let tiny = run.sigma * max_variance.sqrt() < TOL_X;
        let next = Eigen::of(&run.cov, n);
        let ill = next
            .as_ref()
            .is_none_or(|e| e.axis_ratio() * e.axis_ratio() > MAX_CONDITION);
        flat || stagnant || tiny || ill || !run.sigma.is_finite()
    }
}

/// z with P(N(0, 1) > z) = `tail` (0 < tail < ½), by bisection on libm's erfc: exact to
/// about 1e-12 and the same bits on every machine.
fn upper_normal_quantile(tail: f64) -> f64 {
    let (mut low, mut high) = (0.0_f64, 40.0_f64);
    for _ in 0..100 {
        let middle = 0.5 * (low + high);
        if 0.5 * libm::erfc(middle / std::f64::consts::SQRT_2) > tail {
            low = middle;
        } else {
            high = middle;
        }
    }
    0.5 * (low + high)
}

#[cfg(test)]
mod tests {
    use super::upper_normal_quantile;

    #[test]
    fn the_normal_quantile_matches_known_values() {
        for (tail, z) in [
            (0.025, 1.959_963_984_540_054),
            (0.001, 3.090_232_306_167_813_5),
        ] {
            assert!((upper_normal_quantile(tail) - z).abs() < 1e-9, "{tail}");
        }
    }
}
