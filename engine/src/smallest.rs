//! Keeping the `k` smallest items of a list without sorting all of it.

use std::cmp::Ordering;

/// Keeps the `k` smallest items of `items` under `order` (a total order, so which items stay
/// never depends on the input's arrangement), in no particular order: `O(n)` instead of a
/// full sort's `O(n log n)`. Fewer than `k` items are all kept.
pub fn keep_smallest<T>(items: &mut Vec<T>, k: usize, mut order: impl FnMut(&T, &T) -> Ordering) {
    if k == 0 {
        items.clear();
    } else if k < items.len() {
        items.select_nth_unstable_by(k - 1, &mut order);
        items.truncate(k);
    }
}

#[cfg(test)]
mod tests {
    use super::keep_smallest;

    #[test]
    fn keeps_exactly_the_smallest() {
        for k in 0..8 {
            let mut v = vec![5, 3, 9, 1, 7, 3];
            keep_smallest(&mut v, k, |a, b| a.cmp(b));
            v.sort();
            let mut want = vec![1, 3, 3, 5, 7, 9];
            want.truncate(k);
            assert_eq!(v, want, "k = {k}");
        }
    }
}
