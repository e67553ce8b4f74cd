//! Spreading one trial's population over idle cores: the tail of a job, when its last trials
//! run alone, or a job with fewer trials than the process has threads.
//!
//! The trial's own thread evaluates a share of each generation itself and posts the other
//! shares for *helpers*: rayon tasks that stay awake between generations (spinning, then
//! yielding) for [`HELPER_IDLE`], so a share is taken within microseconds rather than after
//! a sleeping pool thread wakes up (which can take a good part of a small generation), and
//! the trial's thread never sleeps while others work. A share no helper has taken when the
//! trial's thread gets to it, the thread takes back and evaluates itself: it never waits for
//! a helper to wake up, only for one that is computing. Results are gathered in index order
//! whoever computed them, and evaluation is pure, so the bits are those of one batch on one
//! thread.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use crate::ga::{Fitness, Score};
use crate::problem::JobSpec;

/// Fewest genomes in a share. Smaller shares fill a vector evaluator's lanes less well, but
/// a helper's core is idle otherwise: late in a trial, when clones leave few genomes to
/// simulate, shares this small still finish the job's last trial sooner than larger ones
/// (`docs/benchmarks.md`).
const MIN_SHARE: usize = 16;

/// How long a helper waits for the next generation's shares before it ends: longer than a
/// generation that is too small to share.
const HELPER_IDLE: Duration = Duration::from_millis(5);

/// Spins between looks at the shared state before a helper or the waiting trial thread
/// yields its core instead.
const SPINS: u32 = 64;

/// The evaluator of one spreading trial: [`Fitness`] over the job's problem, with up to
/// `helpers` helpers.
pub struct Spread {
    shared: Arc<Shared>,
    helpers: usize,
}

struct Shared {
    spec: Arc<JobSpec>,
    /// The generation being evaluated, if any, and a count of rounds posted (bumped once the
    /// round is in place, so a helper that sees it change finds the round).
    round: Mutex<Option<Arc<Round>>>,
    posted: AtomicU64,
    /// Helpers alive now, and how many the trial wants: one more than wanted ends itself
    /// (when new trials start, the spare threads are theirs).
    helpers: AtomicUsize,
    wanted: AtomicUsize,
    /// Shares the helpers have computed (for the trial's log line, and tests).
    helped: AtomicU64,
}

/// One generation's posted shares.
struct Round {
    shares: Vec<Vec<Vec<f64>>>,
    next: AtomicUsize,
    results: Vec<OnceLock<Vec<Score>>>,
    done: AtomicUsize,
}

impl Round {
    /// Take and evaluate shares until none is left untaken; returns how many this call did.
    fn work(&self, spec: &JobSpec) -> u64 {
        let mut worked = 0;
        loop {
            let index = self.next.fetch_add(1, Ordering::AcqRel);
            let Some(share) = self.shares.get(index) else {
                return worked;
            };
            worked += 1;
            // A panic (the model promises none) leaves the result unset for the trial's
            // thread to compute itself; it must not take down the pool.
            let scores = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                spec.problem.score_batch(&as_slices(share))
            }));
            if let Ok(scores) = scores {
                // Set exactly once: `index` was handed out once.
                let _ = self.results[index].set(scores);
            }
            self.done.fetch_add(1, Ordering::AcqRel);
        }
    }
}

impl Spread {
    /// An evaluator for `spec`'s trial; helpers are started as generations need them.
    pub fn new(spec: Arc<JobSpec>) -> Spread {
        Spread {
            shared: Arc::new(Shared {
                spec,
                round: Mutex::new(None),
                posted: AtomicU64::new(0),
                helpers: AtomicUsize::new(0),
                wanted: AtomicUsize::new(0),
                helped: AtomicU64::new(0),
            }),
            helpers: 0,
        }
    }

    /// Use up to `helpers` helpers from now on (0: evaluate on the calling thread alone);
    /// helpers beyond that end themselves.
    pub fn set_helpers(&mut self, helpers: usize) {
        self.helpers = helpers;
        self.shared.wanted.store(helpers, Ordering::Release);
    }

    /// Shares helpers have computed so far.
    pub fn helped(&self) -> u64 {
        self.shared.helped.load(Ordering::Acquire)
    }

    fn ensure_helpers(&self, wanted: usize) {
        let shared = &self.shared;
        while shared.helpers.load(Ordering::Acquire) < wanted {
            shared.helpers.fetch_add(1, Ordering::AcqRel);
            let shared = Arc::clone(shared);
            rayon::spawn(move || helper(&shared));
        }
    }
}

impl Drop for Spread {
    /// The trial is over: its helpers end at once instead of waiting out [`HELPER_IDLE`].
    fn drop(&mut self) {
        self.shared.wanted.store(0, Ordering::Release);
    }
}

impl Fitness for Spread {
    fn fitness_batch(&self, genomes: &[&[f64]]) -> Vec<f64> {
        self.score_batch(genomes)
            .into_iter()
            .map(|score| score.fitness)
            .collect()
    }

    fn score_batch(&self, genomes: &[&[f64]]) -> Vec<Score> {
        let problem = &self.shared.spec.problem;
        let shares = (self.helpers + 1).min(genomes.len() / MIN_SHARE);
        if shares < 2 {
            return problem.score_batch(genomes);
        }
        // Near-equal shares; the first stays with this thread, the others are posted.
        let size = genomes.len().div_ceil(shares);
        let (own, posted) = genomes.split_at(size);
        let posted: Vec<Vec<Vec<f64>>> = posted
            .chunks(size)
            .map(|share| share.iter().map(|genome| genome.to_vec()).collect())
            .collect();
        let round = Arc::new(Round {
            results: posted.iter().map(|_| OnceLock::new()).collect(),
            shares: posted,
            next: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
        });
        set_round(&self.shared, Some(Arc::clone(&round)));
        self.shared.posted.fetch_add(1, Ordering::AcqRel);
        self.ensure_helpers(shares - 1);

        let mut scores = problem.score_batch(own);
        round.work(&self.shared.spec);
        let mut spins = 0;
        while round.done.load(Ordering::Acquire) < round.shares.len() {
            relax(&mut spins);
        }
        set_round(&self.shared, None);
        for (share, result) in round.shares.iter().zip(&round.results) {
            match result.get() {
                Some(result) => scores.extend_from_slice(result),
                None => scores.extend(problem.score_batch(&as_slices(share))),
            }
        }
        scores
    }
}

fn set_round(shared: &Shared, round: Option<Arc<Round>>) {
    // A poisoned lock only means a helper panicked while holding it; the slot is still
    // a plain Option.
    *shared
        .round
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner) = round;
}

/// A helper: evaluate posted shares as they come; end after [`HELPER_IDLE`] without any.
fn helper(shared: &Shared) {
    let mut seen = 0;
    let mut idle = Instant::now();
    let mut spins = 0;
    loop {
        let posted = shared.posted.load(Ordering::Acquire);
        if posted != seen {
            seen = posted;
            let round = shared
                .round
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .clone();
            if let Some(round) = round {
                let worked = round.work(&shared.spec);
                shared.helped.fetch_add(worked, Ordering::AcqRel);
            }
            idle = Instant::now();
            spins = 0;
        } else if surplus(shared) {
            return;
        } else if idle.elapsed() > HELPER_IDLE {
            shared.helpers.fetch_sub(1, Ordering::AcqRel);
            return;
        } else {
            relax(&mut spins);
        }
    }
}

fn as_slices(share: &[Vec<f64>]) -> Vec<&[f64]> {
    share.iter().map(Vec::as_slice).collect()
}

/// Whether this helper is one too many, in which case it has counted itself out.
fn surplus(shared: &Shared) -> bool {
    let helpers = shared.helpers.load(Ordering::Acquire);
    helpers > shared.wanted.load(Ordering::Acquire)
        && shared
            .helpers
            .compare_exchange(helpers, helpers - 1, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
}

/// Wait a little: spin first, then give the core to anyone else who wants it.
fn relax(spins: &mut u32) {
    if *spins < SPINS {
        *spins += 1;
        std::hint::spin_loop();
    } else {
        std::thread::yield_now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::problem::JobRequest;

    /// Whether shared among helpers or not, and however many, the scores are those of one
    /// batch, bit for bit, in order.
    #[test]
    fn spreading_changes_no_bit_and_no_order() {
        let spec = JobRequest {
            preset: Some("profile1".into()),
            ..JobRequest::default()
        }
        .validate(1)
        .expect("profile1");
        let ga = spec.optimiser().expect("GA");
        let state = ga.start(7, 3);
        let genomes: Vec<&[f64]> = state
            .population
            .iter()
            .map(|individual| individual.genome.as_slice())
            .collect();
        let bits = |scores: Vec<f64>| -> Vec<u64> { scores.iter().map(|s| s.to_bits()).collect() };
        let alone = bits(spec.problem.fitness_batch(&genomes));
        let mut spread = Spread::new(Arc::new(spec.clone()));
        for helpers in [0, 1, 3, 20, 1] {
            spread.set_helpers(helpers);
            for count in [genomes.len(), 47, 31, 1] {
                assert_eq!(
                    bits(spread.fitness_batch(&genomes[..count])),
                    alone[..count],
                    "{helpers} helpers, {count} genomes"
                );
            }
        }
        assert!(spread.fitness_batch(&[]).is_empty());

        // Shares a helper computed are gathered too (the loop above may have taken them all
        // back): ask until a helper has computed one, with the same bits every time.
        // On a loaded machine a helper may lose many races in a row: ask as long as it
        // takes (the guard only ends a test that would otherwise hang).
        spread.set_helpers(1);
        let pair = &genomes[..2 * MIN_SHARE];
        let guard = std::time::Instant::now() + std::time::Duration::from_secs(120);
        while spread.helped() == 0 && std::time::Instant::now() < guard {
            assert_eq!(bits(spread.fitness_batch(pair)), alone[..pair.len()]);
            std::thread::yield_now();
        }
        assert!(spread.helped() > 0, "no helper ever took a share");
    }
}
