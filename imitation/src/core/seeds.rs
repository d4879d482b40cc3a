//! Every seed a training run derives from its own `seed` (the run seed), in one place.
//!
//! Two kinds: **environment seeds** (one per episode reset) and **generator seeds** (the
//! ChaCha8 streams of the trainer, the discriminator's initialisation and the scripted
//! expert's noise). The values are those dexlfd has always used, so runs and studies made
//! before this module reproduce; what changed is that training seeds no longer collide when a
//! cycle has more than [`TRAIN_STRIDE`] episodes.
//!
//! Guarantees, for run seeds below 2^12 (every configuration and study here uses 0-99) and
//! runs of fewer than 2^32 training episodes:
//! - training episodes get pairwise distinct seeds, for any number of episodes per cycle
//!   ([`train_episode`]: the cycle's stride grows with it);
//! - test episodes get distinct seeds, the same every epoch, disjoint from the training ones
//!   ([`test_episode`]);
//! - a goal pair the curriculum turns down is reset with a seed that no training or test
//!   episode of the run uses, different for every attempt ([`redraw`]).
//!
//! Padding resets ([`padding`]) make a round of worker environments whole; their episodes are
//! dropped, so their seeds need not be distinct.

/// Training seeds of one cycle take `TRAIN_STRIDE` consecutive values (more when the cycle
/// has more episodes).
pub const TRAIN_STRIDE: u64 = 1000;
/// The start of the test seeds.
const TEST_BASE: u64 = 0xC0FF_EE00_0000;
/// Mixed into a re-drawn seed's low bits (its attempt number goes into bits 48-55).
const REDRAW_MIX: u64 = 0x00C0_FFEE;
/// Flips a round's first seed into a padding seed.
const PADDING_MIX: u64 = 0xFFFF_0000;
/// Generator seeds: the trainer's stream is `run * TRAINER_MUL + 1` (a Weyl-style spread of
/// small run seeds; 0x9E3779B9 is 2^32 / the golden ratio).
const TRAINER_MUL: u64 = 0x9E37_79B9;
const DISCRIMINATOR_MIX: u64 = 0xD15C;
const EXPERT_MIX: u64 = 0x5EED;
const CURRICULUM_MIX: u64 = 0xC0C5;

/// The seed of training episode `i` of cycle `cycle` (counted over the whole run: `epoch *
/// cycles + cycle`), when cycles have `per_cycle` episodes.
pub fn train_episode(run: u64, cycle: u64, i: u64, per_cycle: u64) -> u64 {
    let stride = per_cycle.max(TRAIN_STRIDE);
    ((run << 32) ^ cycle.wrapping_mul(stride)).wrapping_add(i)
}

/// The seed of test episode `i` (the same in every epoch; `dexlfd eval` reuses them).
pub fn test_episode(run: u64, i: u64) -> u64 {
    TEST_BASE.wrapping_add(run << 20).wrapping_add(i)
}

/// The seed for the `attempt`-th reset (1-based, at most 255) after the goal pair that
/// `seed` gave was turned down by the curriculum.
pub fn redraw(seed: u64, attempt: usize) -> u64 {
    seed ^ ((attempt as u64) << 48) ^ REDRAW_MIX
}

/// The seed of an environment that only pads a round (its episode is dropped).
pub fn padding(first_of_round: u64) -> u64 {
    first_of_round ^ PADDING_MIX
}

/// The trainer's generator seed (exploration noise, batch sampling).
pub fn trainer_rng(run: u64) -> u64 {
    run.wrapping_mul(TRAINER_MUL).wrapping_add(1)
}

/// The discriminator's generator seed (initial weights, interpolates of the gradient
/// penalty).
pub fn discriminator_rng(run: u64) -> u64 {
    run ^ DISCRIMINATOR_MIX
}

/// The goal curriculum's generator seed (PL-CGS's fits and discriminator batches).
pub fn curriculum_rng(run: u64) -> u64 {
    run ^ CURRICULUM_MIX
}

/// The scripted expert's generator seed (sub-optimal and teleop noise), from its first
/// environment seed.
pub fn expert_rng(first_seed: u64) -> u64 {
    first_seed ^ EXPERT_MIX
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn training(run: u64, cycles: u64, per_cycle: u64) -> Vec<u64> {
        (0..cycles)
            .flat_map(|c| (0..per_cycle).map(move |i| train_episode(run, c, i, per_cycle)))
            .collect()
    }

    #[test]
    fn training_seeds_are_distinct_for_any_cycle_size() {
        for per_cycle in [1, 2, 999, 1000, 1001, 1500, 4096] {
            let seeds = training(3, 5, per_cycle);
            let set: HashSet<_> = seeds.iter().collect();
            assert_eq!(set.len(), seeds.len(), "{per_cycle} episodes per cycle");
        }
    }

    #[test]
    fn the_values_runs_were_made_with_are_kept() {
        // The formula before this module: ((seed << 32) ^ (cycle * 1000)) + i.
        for (run, c, i) in [(0u64, 0u64, 0u64), (1, 7, 3), (4, 95, 1), (99, 1000, 999)] {
            assert_eq!(train_episode(run, c, i, 2), ((run << 32) ^ (c * 1000)) + i);
            assert_eq!(test_episode(run, i), 0xC0FF_EE00_0000 + (run << 20) + i);
        }
        assert_eq!(trainer_rng(2), 2 * 0x9E37_79B9 + 1);
    }

    #[test]
    fn test_redraw_and_training_seeds_do_not_meet() {
        for run in [0u64, 1, 7, 99, 4095] {
            let train: HashSet<u64> = training(run, 200, 4).into_iter().collect();
            let test: HashSet<u64> = (0..500).map(|i| test_episode(run, i)).collect();
            assert_eq!(test.len(), 500);
            assert!(train.is_disjoint(&test), "run {run}");
            let mut redraws = HashSet::new();
            for &s in train.iter().take(50) {
                for attempt in 1..=100 {
                    assert!(redraws.insert(redraw(s, attempt)), "run {run}");
                }
            }
            assert!(redraws.is_disjoint(&train), "run {run}");
            assert!(redraws.is_disjoint(&test), "run {run}");
        }
    }
}
