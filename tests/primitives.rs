//! The WGSL primitives against their plain-Rust references on lavapipe (or any adapter).

mod common;

use common::*;
use gridrt::internals::primitives::{
    cpu, sort_passes, Compaction, RadixSort, Scan, MAX_BITS_PER_PASS,
};

/// Lengths from the brief: empty, tiny, around one workgroup of 256, 65,537 and a million.
const LENGTHS: &[usize] = &[0, 1, 2, 255, 256, 257, 65_537, 1 << 20];
/// More than 65535 workgroups of 64 invocations with 4 elements each (the smallest shape the
/// tests build): the dispatch must fold into 2D. Also 2^24 + 1, a length whose last chunk
/// holds one element at every default shape.
const BEYOND_ONE_DIMENSION: usize = 65_536 * 256 + 1;
/// Elements per invocation and invocations per workgroup of the folding tests.
const FOLD_ITEMS: u32 = 4;
const FOLD_WORKGROUP: u32 = 64;
/// The scans' `rescan` and compaction's `scatter` run an invocation per block of 8
/// invocations' elements, so their dispatches fold only at smaller workgroups: 8 for the
/// scans at FOLD_ITEMS, 1 for compaction at STRIPED_ITEMS.
const STRIPED_FOLD_SCAN_WORKGROUP: u32 = 8;
/// Compaction's `count_row_trips` runs an invocation per 8 blocks (of FOLD_ITEMS elements
/// where not striped), so its dispatch folds only at 8-invocation workgroups.
const ROW_TRIPS_FOLD_WORKGROUP: u32 = 8;
/// The smallest compaction chunk that reads blocks striped (a multiple of 32).
const STRIPED_ITEMS: u32 = 32;

fn assert_same(what: &str, got: &[u32], want: &[u32]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    if let Some((i, g, w)) = first_mismatch(got, want) {
        panic!("{what}: first mismatch at {i}: GPU {g}, CPU {w}");
    }
}

fn gpu_scan(scan: &Scan, values: &[u32], flags: Option<&[u32]>, seed: u64) -> Vec<u32> {
    let gpu = gpu();
    let input = gpu
        .upload("in", values, wgpu::BufferUsages::empty())
        .unwrap();
    let flags = flags.map(|f| gpu.upload("flags", f, wgpu::BufferUsages::empty()).unwrap());
    let output = garbage_buffer(values.len(), seed);
    let len = len_buffer(values.len());
    run_pass(|pass| {
        scan.record(gpu, pass, &input, flags.as_ref(), &output, &len)
            .unwrap()
    });
    read_u32(&output, values.len())
}

fn check_scan(scan: &Scan, values: &[u32], seed: u64) {
    let got = gpu_scan(scan, values, None, seed);
    assert_same(
        &format!("scan of {}", values.len()),
        &got,
        &cpu::exclusive_scan(values),
    );
}

#[test]
fn exclusive_scan_matches_cpu() {
    let scan = Scan::exclusive(gpu(), 1 << 20).unwrap();
    for (seed, &n) in LENGTHS.iter().enumerate() {
        // Large values make the sums wrap, which both sides must do alike.
        check_scan(&scan, &random_u32(seed as u64, n, 0), seed as u64);
        check_scan(&scan, &random_u32(seed as u64, n, 16), seed as u64 + 100);
    }
    check_scan(&scan, &vec![7; 1000], 1);
    check_scan(&scan, &vec![0; 1000], 2);
}

#[test]
fn exclusive_scan_beyond_65535_workgroups() {
    let n = BEYOND_ONE_DIMENSION;
    let scan = Scan::with_shape(
        gpu(),
        n as u32,
        false,
        FOLD_ITEMS,
        STRIPED_FOLD_SCAN_WORKGROUP,
    )
    .unwrap();
    check_scan(&scan, &random_u32(77, n, 1000), 77);
}

fn check_segmented(scan: &Scan, values: &[u32], flags: &[u32], seed: u64) {
    let got = gpu_scan(scan, values, Some(flags), seed);
    let want = cpu::segmented_exclusive_scan(values, flags);
    assert_same(&format!("segmented scan of {}", values.len()), &got, &want);
}

#[test]
fn segmented_scan_matches_cpu() {
    let scan = Scan::segmented(gpu(), 1 << 20).unwrap();
    for (seed, &n) in LENGTHS.iter().enumerate() {
        let seed = seed as u64;
        let values = random_u32(seed, n, 100);
        // Sparse heads (segments span many blocks), dense heads, and non-0/1 flag values.
        let sparse: Vec<u32> = random_u32(seed + 1, n, 5000)
            .iter()
            .map(|&r| u32::from(r == 0))
            .collect();
        let dense: Vec<u32> = random_u32(seed + 2, n, 3).iter().map(|&r| r * 7).collect();
        check_segmented(&scan, &values, &sparse, seed);
        check_segmented(&scan, &values, &dense, seed + 10);
        check_segmented(&scan, &values, &vec![0; n], seed + 20);
        check_segmented(&scan, &values, &vec![1; n], seed + 30);
    }
}

#[test]
fn segmented_scan_beyond_65535_workgroups() {
    let n = BEYOND_ONE_DIMENSION;
    let scan = Scan::with_shape(
        gpu(),
        n as u32,
        true,
        FOLD_ITEMS,
        STRIPED_FOLD_SCAN_WORKGROUP,
    )
    .unwrap();
    let values = random_u32(5, n, 100);
    let flags: Vec<u32> = random_u32(6, n, 100_000)
        .iter()
        .map(|&r| u32::from(r == 0))
        .collect();
    check_segmented(&scan, &values, &flags, 5);
}

fn check_compaction(compaction: &Compaction, predicate: &[u32], seed: u64) {
    let gpu = gpu();
    let pred = gpu
        .upload("pred", predicate, wgpu::BufferUsages::empty())
        .unwrap();
    let out = garbage_buffer(predicate.len(), seed);
    let count = garbage_buffer(1, seed + 1);
    let len = len_buffer(predicate.len());
    run_pass(|pass| {
        compaction
            .record(gpu, pass, &pred, &len, &out, &count)
            .unwrap()
    });
    let want = cpu::compact(predicate);
    let got_count = read_u32(&count, 1)[0] as usize;
    assert_eq!(
        got_count,
        want.len(),
        "compaction count of {}",
        predicate.len()
    );
    assert_same("compacted indices", &read_u32(&out, got_count), &want);
}

#[test]
fn compaction_matches_cpu() {
    let compaction = Compaction::new(gpu(), 1 << 20).unwrap();
    for (seed, &n) in LENGTHS.iter().enumerate() {
        let seed = seed as u64;
        check_compaction(&compaction, &random_u32(seed, n, 2), seed);
        check_compaction(
            &compaction,
            &random_u32(seed, n, 50)
                .iter()
                .map(|&r| u32::from(r == 0) * r.max(3))
                .collect::<Vec<_>>(),
            seed,
        );
        check_compaction(&compaction, &vec![1; n], seed);
        check_compaction(&compaction, &vec![0; n], seed);
    }
}

#[test]
fn compaction_beyond_65535_workgroups() {
    let n = BEYOND_ONE_DIMENSION;
    let predicate = random_u32(9, n, 2);
    // Contiguous chunks (FOLD_ITEMS is no multiple of 32), then striped blocks.
    let compaction = Compaction::with_shape(gpu(), n as u32, FOLD_ITEMS, FOLD_WORKGROUP).unwrap();
    check_compaction(&compaction, &predicate, 9);
    let compaction = Compaction::with_shape(gpu(), n as u32, STRIPED_ITEMS, 1).unwrap();
    check_compaction(&compaction, &predicate, 10);
    let compaction =
        Compaction::with_shape(gpu(), n as u32, FOLD_ITEMS, ROW_TRIPS_FOLD_WORKGROUP).unwrap();
    check_compaction(&compaction, &predicate, 11);
}

fn check_sort(sort: &RadixSort, keys: &[u32], seed: u64) {
    let gpu = gpu();
    // Values are the original positions, so stability shows in the output.
    let values: Vec<u32> = (0..keys.len() as u32).collect();
    let k = gpu
        .upload("keys", keys, wgpu::BufferUsages::empty())
        .unwrap();
    let v = gpu
        .upload("values", &values, wgpu::BufferUsages::empty())
        .unwrap();
    let len = len_buffer(keys.len());
    run_pass(|pass| sort.record(gpu, pass, &k, &v, &len).unwrap());
    let (want_keys, want_values) = cpu::radix_sort_pairs(keys, &values, sort.key_bits());
    let what = format!(
        "sort of {} on {} bits (seed {seed})",
        keys.len(),
        sort.key_bits()
    );
    assert_same(
        &format!("{what}: keys"),
        &read_u32(&k, keys.len()),
        &want_keys,
    );
    assert_same(
        &format!("{what}: values"),
        &read_u32(&v, keys.len()),
        &want_values,
    );
}

#[test]
fn radix_sort_matches_cpu_and_is_stable() {
    // 0 bits: no pass, the pairs stay as they are; 9: one pass of the widest digit (an odd
    // pass count: the copy back to the caller's buffers); 18: two of 9; 20: 7, 7 and 6 bits;
    // 32: four of 8.
    for key_bits in [0, 1, 8, 9, 18, 20, 32] {
        let sort = RadixSort::new(gpu(), 1 << 20, key_bits).unwrap();
        for (seed, &n) in LENGTHS.iter().enumerate() {
            let seed = seed as u64 + 1000 * key_bits as u64;
            let keys = random_u32(seed, n, 0);
            check_sort(&sort, &keys, seed);
            if n > 2 && n < (1 << 20) {
                // Few distinct keys: long runs of equal keys test stability.
                check_sort(&sort, &random_u32(seed, n, 5), seed + 1);
                let mut sorted = keys.clone();
                sorted.sort_unstable();
                check_sort(&sort, &sorted, seed + 2);
                sorted.reverse();
                check_sort(&sort, &sorted, seed + 3);
                check_sort(&sort, &vec![0xabcd_1234; n], seed + 4);
            }
        }
    }
}

#[test]
fn sort_passes_cover_the_key_bits_in_the_fewest_even_passes() {
    assert!(sort_passes(0, MAX_BITS_PER_PASS).is_empty());
    assert_eq!(sort_passes(18, 9), vec![(0, 9), (9, 9)]);
    assert_eq!(sort_passes(18, 8), vec![(0, 6), (6, 6), (12, 6)]);
    assert_eq!(sort_passes(20, 9), vec![(0, 7), (7, 7), (14, 6)]);
    assert_eq!(sort_passes(32, 9), vec![(0, 8), (8, 8), (16, 8), (24, 8)]);
    for max_bits in [8, MAX_BITS_PER_PASS] {
        for key_bits in 1..=32 {
            let passes = sort_passes(key_bits, max_bits);
            assert_eq!(passes.len() as u32, key_bits.div_ceil(max_bits));
            let mut next = 0;
            for &(shift, bits) in &passes {
                assert_eq!(shift, next, "{key_bits} bits: passes are contiguous");
                assert!((1..=max_bits).contains(&bits));
                assert!(bits + 1 >= passes[0].1, "{key_bits} bits: even {passes:?}");
                next += bits;
            }
            assert_eq!(next, key_bits);
        }
    }
}

/// The sort's dispatches fold like the scan's (same `shared/dispatch.wgsl`), but at its
/// smallest chunk a sort beyond 65535 workgroups needs a digit table of 2^30 entries; this
/// is the longest sort the tests run: one pair in the last chunk, four passes.
#[test]
fn radix_sort_of_16777217_pairs() {
    let n = BEYOND_ONE_DIMENSION;
    let sort = RadixSort::new(gpu(), n as u32, 32).unwrap();
    check_sort(&sort, &random_u32(3, n, 0), 3);
}

#[test]
fn every_items_per_thread_matches_cpu() {
    let n = 100_003;
    let values = random_u32(11, n, 0);
    let flags: Vec<u32> = random_u32(12, n, 50)
        .iter()
        .map(|&r| u32::from(r == 0))
        .collect();
    // Multiples of 4 read whole chunks as vec4, the others a word at a time.
    for items in [2, 3, 8, 32, 100, 1024] {
        let scan = Scan::with_items_per_thread(gpu(), n as u32, false, items).unwrap();
        check_scan(&scan, &values, items as u64);
        let segmented = Scan::with_items_per_thread(gpu(), n as u32, true, items).unwrap();
        check_segmented(&segmented, &values, &flags, items as u64);
        let compaction = Compaction::with_items_per_thread(gpu(), n as u32, items).unwrap();
        check_compaction(&compaction, &flags, items as u64);
    }
    let compaction = Compaction::with_items_per_thread(gpu(), n as u32, 1).unwrap();
    check_compaction(&compaction, &flags, 1);
    // 1 pair per invocation: 9-bit digits would not fit the digit table in one binding, so
    // the sort falls back to 8-bit passes.
    for items in [1, 3, 16, 1000, 16384] {
        let sort = RadixSort::with_items_per_thread(gpu(), n as u32, 18, items).unwrap();
        check_sort(&sort, &values, items as u64);
    }
    assert!(RadixSort::with_items_per_thread(gpu(), 10, 8, 16385).is_err());
    assert!(RadixSort::with_items_per_thread(gpu(), 10, 8, 0).is_err());
    // One element per invocation would never shrink a level.
    assert!(Scan::with_items_per_thread(gpu(), 10, false, 1).is_err());
    assert!(Scan::with_shape(gpu(), 10, false, 4, 257).is_err());
    assert!(Compaction::with_shape(gpu(), 10, 4, 0).is_err());
}

#[test]
fn over_capacity_sets_overflow_and_writes_nothing() {
    let gpu = gpu();
    let scan = Scan::exclusive(gpu, 300).unwrap();
    let input = gpu
        .upload("in", &vec![1u32; 301], wgpu::BufferUsages::empty())
        .unwrap();
    let output = garbage_buffer(301, 4);
    let before = read_u32(&output, 301);
    let len = len_buffer(301);
    run_pass(|pass| scan.record(gpu, pass, &input, None, &output, &len).unwrap());
    assert_eq!(
        read_u32(scan.overflow(), 1),
        vec![301],
        "overflow records the length"
    );
    assert_eq!(
        read_u32(&output, 301),
        before,
        "nothing is written on overflow"
    );

    let sort = RadixSort::new(gpu, 10, 8).unwrap();
    // Descending keys: a sort that ran would reorder them.
    let descending: Vec<u32> = (0..11).rev().collect();
    let keys = gpu
        .upload("k", &descending, wgpu::BufferUsages::empty())
        .unwrap();
    let values = garbage_buffer(11, 5);
    let values_before = read_u32(&values, 11);
    let len = len_buffer(11);
    run_pass(|pass| sort.record(gpu, pass, &keys, &values, &len).unwrap());
    assert_eq!(read_u32(sort.overflow(), 1), vec![11]);
    assert_eq!(
        read_u32(&keys, 11),
        descending,
        "an overflowed sort moves no key"
    );
    assert_eq!(read_u32(&values, 11), values_before, "nor any value");

    let compaction = Compaction::new(gpu, 10).unwrap();
    let count = garbage_buffer(1, 6);
    let indices = garbage_buffer(11, 7);
    let indices_before = read_u32(&indices, 11);
    run_pass(|pass| {
        compaction
            .record(gpu, pass, &keys, &len, &indices, &count)
            .unwrap()
    });
    assert_eq!(read_u32(compaction.overflow(), 1), vec![11]);
    assert_eq!(
        read_u32(&count, 1),
        vec![0],
        "an overflowed compaction reports no indices"
    );
    assert_eq!(read_u32(&indices, 11), indices_before, "and writes none");

    // The overflow word is sticky until the caller clears it; a fitting call then works.
    let fits = len_buffer(5);
    let mut encoder = gpu.encoder("clear");
    encoder.clear_buffer(scan.overflow(), 0, None);
    gpu.submit_and_wait(encoder).unwrap();
    run_pass(|pass| {
        scan.record(gpu, pass, &input, None, &output, &fits)
            .unwrap()
    });
    assert_eq!(read_u32(scan.overflow(), 1), vec![0]);
    assert_eq!(read_u32(&output, 5), vec![0, 1, 2, 3, 4]);

    let no_bits = RadixSort::new(gpu, 10, 0).unwrap();
    run_pass(|pass| no_bits.record(gpu, pass, &keys, &values, &len).unwrap());
    assert_eq!(
        read_u32(no_bits.overflow(), 1),
        vec![11],
        "0 key bits still checks the length"
    );
}

#[test]
fn invalid_arguments_are_typed_errors() {
    let gpu = gpu();
    assert!(matches!(
        RadixSort::new(gpu, 10, 33),
        Err(gridrt::GpuError::InvalidArgument(_))
    ));
    assert!(matches!(
        Scan::exclusive(gpu, u32::MAX),
        Err(gridrt::GpuError::CapacityTooLarge { .. })
    ));
    let scan = Scan::exclusive(gpu, 10).unwrap();
    let b = garbage_buffer(10, 1);
    let mut encoder = gpu.encoder("bad");
    let mut pass = encoder.begin_compute_pass(&Default::default());
    assert!(matches!(
        scan.record(gpu, &mut pass, &b, Some(&b), &b, &b),
        Err(gridrt::GpuError::InvalidArgument(_))
    ));
}

/// Repeated calls with the same buffers reuse their bind groups; new data and new lengths in
/// those buffers must still be what is scanned and sorted.
#[test]
fn repeated_calls_on_the_same_buffers_see_new_data() {
    let gpu = gpu();
    let n = 5000;
    let scan = Scan::exclusive(gpu, n as u32).unwrap();
    let sort = RadixSort::new(gpu, n as u32, 13).unwrap();
    let input = garbage_buffer(n, 1);
    let output = garbage_buffer(n, 2);
    let keys = garbage_buffer(n, 3);
    let values = garbage_buffer(n, 4);
    let len = len_buffer(n);
    for (round, m) in [(0u64, n), (1, 1234), (2, n)] {
        let data = random_u32(10 + round, m, 1 << 13);
        let positions: Vec<u32> = (0..m as u32).collect();
        gpu.queue
            .write_buffer(&input, 0, bytemuck::cast_slice(&data));
        gpu.queue
            .write_buffer(&keys, 0, bytemuck::cast_slice(&data));
        gpu.queue
            .write_buffer(&values, 0, bytemuck::cast_slice(&positions));
        gpu.queue
            .write_buffer(&len, 0, bytemuck::bytes_of(&(m as u32)));
        run_pass(|pass| {
            scan.record(gpu, pass, &input, None, &output, &len).unwrap();
            sort.record(gpu, pass, &keys, &values, &len).unwrap();
        });
        let what = format!("round {round}");
        assert_same(&what, &read_u32(&output, m), &cpu::exclusive_scan(&data));
        let (want_keys, want_values) = cpu::radix_sort_pairs(&data, &positions, 13);
        assert_same(&what, &read_u32(&keys, m), &want_keys);
        assert_same(&what, &read_u32(&values, m), &want_values);
    }
}

/// Subgroup-scan shapes: the default, a workgroup smaller than any subgroup (partial
/// subgroups), the longest chunks, and middle sizes.
const SUBGROUP_SHAPES: &[(u32, u32)] = &[(8, 256), (4, 1), (4, 4), (64, 256), (16, 32)];

/// `ScanKernels::Subgroup` where the device has subgroups (lavapipe does through wgpu 30;
/// wgpu's GL backend has none, and the test then only checks that asking for them is a typed
/// error).
#[test]
fn subgroup_scans_match_cpu() {
    let gpu = gpu();
    if !gpu.supports_subgroups() {
        eprintln!(
            "subgroup scans skipped: {} has no subgroups (wgpu::Features::SUBGROUP)",
            gpu.describe()
        );
        assert!(matches!(
            Scan::subgroup(gpu, 10, false, 8, 256),
            Err(gridrt::GpuError::InvalidArgument(_))
        ));
        return;
    }
    let n = 1 << 20;
    for &(items, workgroup) in SUBGROUP_SHAPES {
        let scan = Scan::subgroup(gpu, n as u32, false, items, workgroup).unwrap();
        let segmented = Scan::subgroup(gpu, n as u32, true, items, workgroup).unwrap();
        let tile = (items * workgroup) as usize;
        for (seed, &len) in LENGTHS
            .iter()
            .chain(&[tile - 1, tile, tile + 1, tile * tile + 3])
            .filter(|&&len| len <= n)
            .enumerate()
        {
            let seed = seed as u64 + 100 * u64::from(items * workgroup);
            check_scan(&scan, &random_u32(seed, len, 0), seed);
            let values = random_u32(seed, len, 100);
            let sparse: Vec<u32> = random_u32(seed + 1, len, 3000)
                .iter()
                .map(|&r| u32::from(r == 0))
                .collect();
            let dense: Vec<u32> = random_u32(seed + 2, len, 3)
                .iter()
                .map(|&r| r * 5)
                .collect();
            check_segmented(&segmented, &values, &sparse, seed);
            check_segmented(&segmented, &values, &dense, seed + 1);
            check_segmented(&segmented, &values, &vec![1; len], seed + 2);
            check_segmented(&segmented, &values, &vec![0; len], seed + 3);
        }
        check_scan(&scan, &vec![7; 5000], 1);
    }
    for (items, workgroup) in [(6, 256), (2, 256), (68, 256), (8, 48), (8, 512)] {
        assert!(
            Scan::subgroup(gpu, 10, false, items, workgroup).is_err(),
            "{items} x {workgroup}"
        );
    }
}

/// Tiles of 4 elements (one-invocation workgroups): 65537 workgroups, folded into 2D.
#[test]
fn subgroup_scan_beyond_65535_workgroups() {
    let gpu = gpu();
    if !gpu.supports_subgroups() {
        eprintln!("subgroup scan skipped: {} has no subgroups", gpu.describe());
        return;
    }
    let n = 65_536 * 4 + 1;
    let scan = Scan::subgroup(gpu, n as u32, false, 4, 1).unwrap();
    check_scan(&scan, &random_u32(21, n, 0), 21);
    let segmented = Scan::subgroup(gpu, n as u32, true, 4, 1).unwrap();
    let flags: Vec<u32> = random_u32(22, n, 1000)
        .iter()
        .map(|&r| u32::from(r == 0))
        .collect();
    check_segmented(&segmented, &random_u32(23, n, 100), &flags, 22);
}

/// Defaults per adapter class: CPU devices get the shapes measured on lavapipe, GPUs the
/// subgroup scans only where they have subgroups.
#[test]
fn primitive_defaults_follow_the_adapter_class() {
    use gridrt::internals::primitives::{PrimitiveConfig, ScanKernels};
    let adapter = |device_type| wgpu::AdapterInfo {
        device_type,
        ..gpu().adapter_info.clone()
    };
    for subgroups in [false, true] {
        assert_eq!(
            PrimitiveConfig::for_adapter(&adapter(wgpu::DeviceType::Cpu), subgroups),
            PrimitiveConfig::CPU_DEVICE
        );
        let discrete =
            PrimitiveConfig::for_adapter(&adapter(wgpu::DeviceType::DiscreteGpu), subgroups);
        assert_eq!(discrete.sort_items, PrimitiveConfig::GPU.sort_items);
        let kernels = if subgroups {
            ScanKernels::Subgroup
        } else {
            ScanKernels::Chunked
        };
        assert_eq!(discrete.scan_kernels, kernels);
    }
    // Every default shape builds (the subgroup one where the device has subgroups).
    for config in [PrimitiveConfig::CPU_DEVICE, PrimitiveConfig::GPU] {
        let config = PrimitiveConfig {
            scan_kernels: if gpu().supports_subgroups() {
                config.scan_kernels
            } else {
                ScanKernels::Chunked
            },
            ..config
        };
        let scan = Scan::with_config(gpu(), 3000, false, &config).unwrap();
        check_scan(&scan, &random_u32(31, 3000, 0), 31);
        let sort = RadixSort::with_items_per_thread(gpu(), 3000, 32, config.sort_items).unwrap();
        check_sort(&sort, &random_u32(32, 3000, 0), 32);
    }
}
