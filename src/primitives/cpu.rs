//! Plain-Rust references of the GPU primitives: the same results, element for element.

/// Exclusive scan with wrapping u32 addition.
pub fn exclusive_scan(values: &[u32]) -> Vec<u32> {
    let mut sum = 0u32;
    values
        .iter()
        .map(|&v| {
            let before = sum;
            sum = sum.wrapping_add(v);
            before
        })
        .collect()
}

/// Segmented exclusive scan: the running sum restarts at every element whose head flag is
/// non-zero, so `out[i]` sums `values[s..i]` (exclusive) with `s` the last head at or before `i`.
pub fn segmented_exclusive_scan(values: &[u32], head_flags: &[u32]) -> Vec<u32> {
    assert_eq!(values.len(), head_flags.len(), "one flag per value");
    let mut sum = 0u32;
    values
        .iter()
        .zip(head_flags)
        .map(|(&v, &flag)| {
            if flag != 0 {
                sum = 0;
            }
            let before = sum;
            sum = sum.wrapping_add(v);
            before
        })
        .collect()
}

/// The indices of the non-zero predicates, in increasing order.
pub fn compact(predicate: &[u32]) -> Vec<u32> {
    predicate
        .iter()
        .enumerate()
        .filter(|(_, &p)| p != 0)
        .map(|(i, _)| i as u32)
        .collect()
}

/// Stable sort of (key, value) pairs by the low `key_bits` bits of the key.
pub fn radix_sort_pairs(keys: &[u32], values: &[u32], key_bits: u32) -> (Vec<u32>, Vec<u32>) {
    assert_eq!(keys.len(), values.len(), "one value per key");
    let mask = if key_bits >= 32 {
        u32::MAX
    } else {
        (1u32 << key_bits) - 1
    };
    let mut pairs: Vec<(u32, u32)> = keys.iter().copied().zip(values.iter().copied()).collect();
    pairs.sort_by_key(|&(k, _)| k & mask);
    pairs.into_iter().unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scans_by_hand() {
        assert_eq!(exclusive_scan(&[3, 1, 4, 1, 5]), vec![0, 3, 4, 8, 9]);
        assert_eq!(
            segmented_exclusive_scan(&[3, 1, 4, 1, 5], &[1, 0, 1, 0, 0]),
            vec![0, 3, 0, 4, 5]
        );
        assert_eq!(exclusive_scan(&[u32::MAX, 2, 0]), vec![0, u32::MAX, 1]);
    }

    #[test]
    fn compaction_and_sort_by_hand() {
        assert_eq!(compact(&[0, 7, 0, 1, 1]), vec![1, 3, 4]);
        let (k, v) = radix_sort_pairs(&[0x13, 0x02, 0x23, 0x01], &[0, 1, 2, 3], 4);
        assert_eq!(k, vec![0x01, 0x02, 0x13, 0x23]);
        assert_eq!(v, vec![3, 1, 0, 2]);
    }
}
