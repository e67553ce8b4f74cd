//! The vector kernels' entry points, each compiled with its target feature so that the
//! loop ([`run_from`]) and every helper inlined into it use the vector instructions: AVX2
//! (one group of four lanes, or two stepped as one) and AVX-512.

use super::prepared::Prepared;
use super::refill::InFlight;
use super::step::{run, run_from, squared_pose};
use crate::model::jump::Jump;
use crate::model::lanes::Real;
use crate::model::lanes::avx2::F64x4;
use crate::model::lanes::avx512::F64x8;
use crate::model::lanes::pair::Pair;

/// [`run`] on AVX2 lanes: four, or two groups of four stepped as one ([`Pair`]) for the
/// kinds whose pose's chain is long — the rigid hip with the foot offset on equal links (a
/// square root and a division, then `angle_of`) and unequal links (`asin` and `acos`): a
/// second group's independent step fills the reorder window while one waits on that chain
/// (the same bits either way). The centred rigid hip gains less, less than a short batch's
/// end costs at eight lanes: it takes two groups only on long batches. The SEA hips keep one
/// group.
///
/// A pair hands its jumps to one group once every leg is loaded and at most four lanes are
/// busy ([`run_from`]), so that a batch's end idles four lanes at most, not eight.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn run_avx2<
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
>(
    legs: &[&Prepared],
    out: &mut [Jump],
) {
    // A batch's end leaves lanes idle while its last jumps finish, about half a jump each,
    // twice as many at eight lanes: on a search's batches of some 150 legs that cost more
    // than the centred rigid hip gains (below), on `simulate`'s long ones it does not.
    const LONG_BATCH: usize = 1024;
    let long = legs.len() >= LONG_BATCH;
    if squared_pose(LINKS, SEA) || LINKS == 0 || (LINKS == 2 && !SEA && long) {
        // SAFETY: the caller's contract.
        let rest = unsafe {
            avx2_run_from::<Pair<F64x4>, ENERGY, LINKS, SEA, PRINTED>(
                legs,
                out,
                &[],
                0,
                F64x4::LANES,
            )
        };
        // SAFETY: the same.
        unsafe {
            avx2_run_from::<F64x4, ENERGY, LINKS, SEA, PRINTED>(legs, out, &rest, legs.len(), 0)
        };
    } else {
        run::<F64x4, ENERGY, LINKS, SEA, PRINTED, ()>(legs, out, &mut ());
    }
}

/// [`run_from`] on AVX2 lanes of type `V`, its loop a function of its own.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn avx2_run_from<
    V: Real,
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
>(
    legs: &[&Prepared],
    out: &mut [Jump],
    pending: &[InFlight],
    from: usize,
    handoff: usize,
) -> Vec<InFlight> {
    run_from::<V, ENERGY, LINKS, SEA, PRINTED, ()>(legs, out, &mut (), pending, from, handoff)
}

/// [`run`] on eight AVX-512 lanes, one group to the batch's end.
///
/// # Safety
/// The CPU must support AVX-512F.
#[target_feature(enable = "avx512f")]
pub(crate) unsafe fn run_avx512<
    const ENERGY: bool,
    const LINKS: u8,
    const SEA: bool,
    const PRINTED: bool,
>(
    legs: &[&Prepared],
    out: &mut [Jump],
) {
    run::<F64x8, ENERGY, LINKS, SEA, PRINTED, ()>(legs, out, &mut ());
}

#[cfg(test)]
mod tests {
    /// Jumps handed from one lane type to another mid-stance ([`super::run_from`]), at every
    /// handoff size and with more jumps pending than the next type has lanes, end as they do
    /// alone, to the bit.
    #[test]
    fn handed_over_jumps_equal_single_jumps_bitwise() {
        use super::{F64x4, InFlight, Jump, Pair, avx2_run_from, run, run_from};
        use crate::model::{Genome, Leg, Variant};
        if !is_x86_feature_detected!("avx2") {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        // Equal links with the foot offset and a rigid hip (the kernel's `LINKS` = 1), of
        // different lengths so that the jumps end at different steps.
        let legs: Vec<Leg> = (0..37)
            .map(|i| {
                let x = f64::from(i);
                let genome = Genome {
                    x_f0: 0.004 * (x % 9.0 - 4.0) + 0.001,
                    i_h: Some(vec![1.0 - x % 4.0, -7.5]),
                    t_h: vec![0.05 + 0.003 * (x % 17.0)],
                    i_k: Some(vec![2.0 + x % 3.0, 12.0]),
                    t_k: vec![0.06 + 0.002 * (x % 13.0)],
                    ..Genome::prototype(0.1 + 0.0007 * (x % 101.0))
                };
                Leg::new(&genome, Variant::Default).unwrap()
            })
            .collect();
        assert!(legs.iter().all(|leg| leg.kind() == 1));
        let legs: Vec<_> = legs.iter().map(|leg| &leg.prepared).collect();
        let alone: Vec<String> = legs
            .iter()
            .map(|leg| {
                let mut out = [Jump::UNSET];
                run::<f64, true, 1, false, false, ()>(&[leg], &mut out, &mut ());
                format!("{:?}", out[0])
            })
            .collect();
        for handoff in 0..=8 {
            let mut out = vec![Jump::UNSET; legs.len()];
            // SAFETY: the CPU has AVX2 (checked above).
            let rest: Vec<InFlight> = unsafe {
                avx2_run_from::<Pair<F64x4>, true, 1, false, false>(
                    &legs,
                    &mut out,
                    &[],
                    0,
                    handoff,
                )
            };
            assert!(rest.len() <= handoff, "{handoff}: {} handed on", rest.len());
            // SAFETY: as above.
            let rest = unsafe {
                avx2_run_from::<F64x4, true, 1, false, false>(&legs, &mut out, &rest, legs.len(), 2)
            };
            let rest = run_from::<f64, true, 1, false, false, ()>(
                &legs,
                &mut out,
                &mut (),
                &rest,
                legs.len(),
                0,
            );
            assert!(rest.is_empty());
            let got: Vec<String> = out.iter().map(|jump| format!("{jump:?}")).collect();
            assert_eq!(got, alone, "handoff at {handoff} busy lanes");
        }
    }
}
