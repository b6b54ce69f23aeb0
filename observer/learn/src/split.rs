//! Seeded split of the conditions into training and test sets (observer/doc/DESIGN.md §7: never by sample).

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// Splits condition ids into `(train, test)`, both sorted.
///
/// Duplicates are removed first. The test set holds `round(n · test_fraction)` conditions,
/// clamped so that each side keeps at least one condition when there are two or more, chosen
/// by a ChaCha8 shuffle seeded with `seed` (the same inputs always give the same split).
/// `test_fraction` is clamped to `[0, 1]`; a NaN counts as 0.
pub fn split_conditions(ids: &[usize], test_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let mut ids = ids.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let n = ids.len();
    let frac = if test_fraction.is_nan() {
        0.0
    } else {
        test_fraction.clamp(0.0, 1.0)
    };
    let mut n_test = (n as f64 * frac).round() as usize;
    if n >= 2 {
        n_test = n_test.clamp(1, n - 1);
    } else {
        n_test = n_test.min(n);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    ids.shuffle(&mut rng);
    let mut test = ids[..n_test].to_vec();
    let mut train = ids[n_test..].to_vec();
    test.sort_unstable();
    train.sort_unstable();
    (train, test)
}
