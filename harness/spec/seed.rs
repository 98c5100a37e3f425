//! Seeds and the seeded random stream: every random draw in flowbench comes from here.
//!
//! The trial seed is `splitmix64(base_seed ^ fnv1a(task_id) ^ trial)` (docs/conventions.md), so a trial
//! is the same scene on every engine and for any number of workers.

/// One step of the SplitMix64 mixer.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// 64-bit FNV-1a: a stable hash of a task id, independent of Rust's std hasher.
pub fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

/// The seed of one trial of one task.
pub fn trial_seed(base_seed: u64, task_id: &str, trial: u32) -> u64 {
    splitmix64(base_seed ^ fnv1a(task_id) ^ u64::from(trial))
}

/// The seed of scene `clip` of `task` in an exported dataset's `split` (its views share it): a
/// namespace of its own (the split's name is hashed in), so that no exported scene is an
/// evaluation trial's (checked on the built scenes by `dataset::export`'s
/// `no_exported_scene_starts_as_an_evaluation_trial`).
pub fn export_seed(base_seed: u64, split: &str, task_id: &str, clip: u32) -> u64 {
    splitmix64(splitmix64(base_seed ^ fnv1a(&format!("export/{split}"))) ^ fnv1a(task_id) ^ u64::from(clip))
}

/// A seeded random stream (SplitMix64 sequence). Passed explicitly into every component that
/// draws, never global.
#[derive(Debug, Clone)]
pub struct SeedRng {
    state: u64,
}

impl SeedRng {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// An independent stream for a named purpose, so adding draws in one place does not shift
    /// the draws of another.
    pub fn fork(&self, purpose: &str) -> SeedRng {
        SeedRng::new(splitmix64(self.state ^ fnv1a(purpose)))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi]; a degenerate range returns lo.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform index in 0..n (n > 0).
    pub fn index(&mut self, n: usize) -> usize {
        (self.uniform() * n as f64) as usize % n.max(1)
    }

    /// `k` distinct indices of 0..n (all of them when k ≥ n), uniform, in the order drawn: a
    /// partial Fisher–Yates shuffle.
    pub fn distinct(&mut self, n: usize, k: usize) -> Vec<usize> {
        let k = k.min(n);
        let mut idx: Vec<usize> = (0..n).collect();
        for i in 0..k {
            let j = i + self.index(n - i);
            idx.swap(i, j);
        }
        idx.truncate(k);
        idx
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_reference_vectors() {
        assert_eq!(fnv1a(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a("a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn splitmix64_matches_reference_vector() {
        // First output of the reference SplitMix64 generator seeded with 0.
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
    }

    #[test]
    fn trial_seeds_differ_by_task_and_trial() {
        let a = trial_seed(0, "safe-open", 0);
        assert_ne!(a, trial_seed(0, "safe-open", 1));
        assert_ne!(a, trial_seed(0, "safe-close", 0));
        assert_eq!(a, trial_seed(0, "safe-open", 0));
    }

    // The seeds only: that the scenes they draw differ too is
    // `dataset::export::tests::no_exported_scene_starts_as_an_evaluation_trial`.
    #[test]
    fn export_seeds_never_meet_evaluation_seeds() {
        let tasks = ["safe-open", "mug-pickup", "clothes-fold", "drawer-close"];
        let mut trials = std::collections::HashSet::new();
        for base in 0..4 {
            for t in tasks {
                trials.extend((0..2000).map(|k| trial_seed(base, t, k)));
            }
        }
        let mut clips = std::collections::HashSet::new();
        for base in 0..4 {
            for split in ["train", "val", "test"] {
                for t in tasks {
                    clips.extend((0..2000).map(|k| export_seed(base, split, t, k)));
                }
            }
        }
        assert_eq!(clips.len(), 4 * 3 * 4 * 2000, "clip seeds collide among themselves");
        assert!(trials.is_disjoint(&clips));
    }

    #[test]
    fn uniform_stays_in_range_and_streams_are_reproducible() {
        let mut r = SeedRng::new(7);
        let mut s = SeedRng::new(7);
        for _ in 0..1000 {
            let x = r.range(-2.0, 3.0);
            assert!((-2.0..=3.0).contains(&x));
            assert_eq!(x, s.range(-2.0, 3.0));
        }
        assert_ne!(r.fork("a").next_u64(), r.fork("b").next_u64());
    }
}
