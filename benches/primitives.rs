//! `cargo bench --bench primitives`: scan, segmented scan, compaction and 32- and 18-bit
//! key-value radix sort at 1M, 4M and 16M elements, each beside two copies of the same input
//! bytes, the device's buffer copy (`copy_buffer_to_buffer`, a CPU memcpy on lavapipe) and the
//! fastest WGSL copy kernel found (`shaders/copy.wgsl`, the ceiling for a kernel), and Rust's
//! `sort_unstable_by_key` (the CPU baseline), all measured in the same run. Every sample of an
//! operation is followed at once by a sample of each of its baselines, and the ratio columns
//! are medians of those paired ratios, so a load that changes by the second on a shared
//! machine moves both sides of a ratio alike. The scans run with both kernel sets where the
//! device has subgroups. GPU times come from timestamp queries where the adapter has them,
//! else from the wall clock around submit-and-wait. Prints a table after criterion's own
//! output. `GRIDRT_BENCH_SIZES=1048576,4194304` overrides the sizes;
//! `GRIDRT_BENCH_SORT_ITEMS=256,1024,4096` adds 32-bit sorts with those pairs per invocation.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use criterion::Criterion;
use gridrt::internals::kernel::Kernel;
use gridrt::internals::primitives::{Compaction, PrimitiveConfig, RadixSort, Scan, ScanKernels};
use gridrt::internals::timing::PassTimer;
use gridrt::Gpu;

/// Samples per (operation, size): seconds, and for each baseline the baseline's time over
/// the operation's in the sample taken right after.
static SAMPLES: Mutex<BTreeMap<(String, usize), Vec<f64>>> = Mutex::new(BTreeMap::new());

fn record(op: &str, n: usize, seconds: f64) {
    SAMPLES
        .lock()
        .unwrap()
        .entry((op.to_string(), n))
        .or_default()
        .push(seconds);
}

/// The key of the paired ratios of `op` against `baseline`.
fn ratio_key(op: &str, baseline: &str) -> String {
    format!("{op} / {baseline}")
}

/// The table's rows in the order measured: (operation, size, input bytes "4n" or "8n").
static ROWS: Mutex<Vec<(String, usize, String)>> = Mutex::new(Vec::new());

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `encode` in one timed compute pass and returns its GPU time.
fn time_pass(
    gpu: &Gpu,
    timer: &RefCell<PassTimer>,
    encode: &dyn Fn(&mut wgpu::ComputePass<'_>),
) -> f64 {
    let mut timer = timer.borrow_mut();
    let mut encoder = gpu.encoder("bench");
    {
        let mut pass = timer.begin_pass(&mut encoder, "op").unwrap();
        encode(&mut pass);
    }
    timer.resolve(&mut encoder);
    let start = Instant::now();
    gpu.submit_and_wait(encoder).unwrap();
    let wall = start.elapsed().as_secs_f64();
    match timer.read(gpu).unwrap() {
        Some(passes) => passes[0].1 * 1e-3,
        None => wall,
    }
}

/// Copy of `bytes` bytes between two buffers, the bandwidth ceiling.
fn time_copy(gpu: &Gpu, from: &wgpu::Buffer, to: &wgpu::Buffer, bytes: u64) -> f64 {
    let mut encoder = gpu.encoder("copy");
    encoder.copy_buffer_to_buffer(from, 0, to, 0, bytes);
    let start = Instant::now();
    gpu.submit_and_wait(encoder).unwrap();
    start.elapsed().as_secs_f64()
}

/// The copy kernel's workgroups for `words` words: 4 vec4 per invocation.
fn copy_workgroups(words: usize, workgroup_size: u32) -> u32 {
    assert!(words % 4 == 0, "the copy kernel copies whole vec4");
    let workgroups = words.div_ceil(4 * 4 * workgroup_size as usize);
    assert!(
        workgroups <= 65535,
        "the copy kernel does not fold its dispatch"
    );
    workgroups as u32
}

fn data(n: usize, seed: u32) -> Vec<u32> {
    // xorshift: deterministic and fast enough for 16M elements.
    let mut x = seed | 1;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let gpu = Gpu::new().expect("a GPU adapter");
    let sizes: Vec<usize> = std::env::var("GRIDRT_BENCH_SIZES")
        .map(|s| {
            s.split(',')
                .map(|x| x.trim().parse().expect("sizes are integers"))
                .collect()
        })
        .unwrap_or_else(|_| vec![1 << 20, 1 << 22, 1 << 24]);
    eprintln!("adapter: {}", gpu.describe());
    let sort_items: Vec<u32> = std::env::var("GRIDRT_BENCH_SORT_ITEMS")
        .map(|s| {
            s.split(',')
                .map(|x| x.trim().parse().expect("pairs per invocation are integers"))
                .collect()
        })
        .unwrap_or_default();
    let config = PrimitiveConfig::for_gpu(&gpu);
    eprintln!("primitive shapes: {config:?}");
    let mut scan_kernels = vec![ScanKernels::Chunked];
    if gpu.supports_subgroups() {
        scan_kernels.push(ScanKernels::Subgroup);
    }
    let timer = RefCell::new(PassTimer::new(&gpu, 1));
    // 1024 invocations were fastest on lavapipe; WebGPU guarantees only 256.
    let copy_workgroup = gpu
        .limits
        .max_compute_invocations_per_workgroup
        .min(gpu.limits.max_compute_workgroup_size_x)
        .min(1024);
    let copy_kernel = Kernel::new(
        &gpu,
        "copy.wgsl",
        "copy_quads",
        &[("WORKGROUP_SIZE", f64::from(copy_workgroup))],
    )
    .unwrap();
    let none = wgpu::BufferUsages::empty();
    let mut group = c.benchmark_group("primitives");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500));
    for &n in &sizes {
        let keys = data(n, 1);
        let flags: Vec<u32> = data(n, 2)
            .iter()
            .map(|&r| u32::from(r % 1000 == 0))
            .collect();
        let predicate: Vec<u32> = keys.iter().map(|&k| k & 1).collect();
        let predicate = gpu.upload("predicate", &predicate, none).unwrap();
        let a = gpu.upload("a", &keys, none).unwrap();
        let b = gpu.upload("b", &flags, none).unwrap();
        let out = gpu.storage_buffer("out", 4 * n as u64, none).unwrap();
        let spare = gpu.storage_buffer("spare", 8 * n as u64, none).unwrap();
        let len = gpu.upload("len", &[n as u32], none).unwrap();
        let count = gpu.storage_buffer("count", 4, none).unwrap();
        let scans: Vec<(ScanKernels, Scan, Scan)> = scan_kernels
            .iter()
            .map(|&kernels| {
                let shape = PrimitiveConfig {
                    scan_kernels: kernels,
                    ..config
                };
                (
                    kernels,
                    Scan::with_config(&gpu, n as u32, false, &shape).unwrap(),
                    Scan::with_config(&gpu, n as u32, true, &shape).unwrap(),
                )
            })
            .collect();
        let compaction = Compaction::new(&gpu, n as u32).unwrap();
        let mut sorts = vec![
            (
                "sort 32-bit".to_string(),
                RadixSort::new(&gpu, n as u32, 32).unwrap(),
            ),
            (
                "sort 18-bit".to_string(),
                RadixSort::new(&gpu, n as u32, 18).unwrap(),
            ),
        ];
        for &items in &sort_items {
            sorts.push((
                format!("sort 32-bit, {items} per invocation"),
                RadixSort::with_items_per_thread(&gpu, n as u32, 32, items).unwrap(),
            ));
        }
        let sort_keys = gpu.upload("sort keys", &keys, none).unwrap();
        let sort_values = gpu
            .storage_buffer("sort values", 4 * n as u64, none)
            .unwrap();
        let pair_bytes = gpu.storage_buffer("pairs", 8 * n as u64, none).unwrap();
        let pair_words = gpu.upload("2n", &[2 * n as u32], none).unwrap();
        let copy_groups = |words_len: &wgpu::Buffer, from: &wgpu::Buffer, to: &wgpu::Buffer| {
            copy_kernel
                .bind(
                    &gpu,
                    &[("len", words_len), ("quads_in", from), ("quads_out", to)],
                )
                .unwrap()
        };
        let copy_4n = copy_groups(&len, &a, &out);
        let copy_8n = copy_groups(&pair_words, &pair_bytes, &spare);
        let kernel_copy = |group: &wgpu::BindGroup, words: usize| {
            time_pass(&gpu, &timer, &|p| {
                copy_kernel.dispatch_grid(p, group, [copy_workgroups(words, copy_workgroup), 1, 1])
            })
        };
        let cpu_sort = || {
            let mut pairs: Vec<(u32, u32)> = keys.iter().copied().zip(0..).collect();
            let start = Instant::now();
            pairs.sort_unstable_by_key(|p| p.0);
            std::hint::black_box(&pairs);
            start.elapsed().as_secs_f64()
        };
        let (gpu, a, out, pair_bytes, spare) = (&gpu, &a, &out, &pair_bytes, &spare);
        let (copy_4n, copy_8n) = (&copy_4n, &copy_8n);
        // The baselines of an operation on `bytes` input bytes (4n or 8n), each sampled right
        // after the operation.
        let baselines = |bytes: &str, sort: bool| -> Vec<(String, Box<dyn Fn() -> f64 + '_>)> {
            let wide = bytes == "8n";
            let mut list: Vec<(String, Box<dyn Fn() -> f64 + '_>)> = vec![
                (
                    format!("copy {bytes} bytes"),
                    Box::new(move || {
                        if wide {
                            time_copy(gpu, pair_bytes, spare, 8 * n as u64)
                        } else {
                            time_copy(gpu, a, out, 4 * n as u64)
                        }
                    }),
                ),
                (
                    format!("kernel copy {bytes} bytes"),
                    Box::new(move || {
                        if wide {
                            kernel_copy(copy_8n, 2 * n)
                        } else {
                            kernel_copy(copy_4n, n)
                        }
                    }),
                ),
            ];
            if sort {
                list.push(("cpu sort_unstable_by_key".into(), Box::new(cpu_sort)));
            }
            list
        };

        let mut measure = |name: &str, bytes: &str, f: &mut dyn FnMut() -> f64| {
            let sort = name.starts_with("sort");
            let baselines: Vec<_> = baselines(bytes, sort)
                .into_iter()
                .filter(|(baseline, _)| baseline != name)
                .collect();
            ROWS.lock()
                .unwrap()
                .push((name.to_string(), n, bytes.to_string()));
            group.bench_function(format!("{name}/{n}"), |bencher| {
                bencher.iter_custom(|iters| {
                    let mut total = 0.0;
                    for _ in 0..iters {
                        let s = f();
                        record(name, n, s);
                        for (baseline, time) in &baselines {
                            let b = time();
                            record(baseline, n, b);
                            record(&ratio_key(name, baseline), n, b / s);
                        }
                        total += s;
                    }
                    Duration::from_secs_f64(total)
                })
            });
        };
        for (kernels, scan, segmented) in &scans {
            let kernels = kernels.name();
            measure(&format!("scan, {kernels}"), "4n", &mut || {
                time_pass(gpu, &timer, &|p| {
                    scan.record(gpu, p, a, None, out, &len).unwrap()
                })
            });
            measure(&format!("segmented scan, {kernels}"), "8n", &mut || {
                time_pass(gpu, &timer, &|p| {
                    segmented.record(gpu, p, a, Some(&b), out, &len).unwrap()
                })
            });
        }
        measure("compaction", "4n", &mut || {
            time_pass(gpu, &timer, &|p| {
                compaction
                    .record(gpu, p, &predicate, &len, out, &count)
                    .unwrap()
            })
        });
        for (name, sort) in &sorts {
            measure(name, "8n", &mut || {
                // Re-sorting sorted keys costs the same in an LSD sort: no reset needed.
                time_pass(gpu, &timer, &|p| {
                    sort.record(gpu, p, &sort_keys, &sort_values, &len).unwrap()
                })
            });
        }
        measure("kernel copy 4n bytes", "4n", &mut || {
            kernel_copy(copy_4n, n)
        });
        measure("cpu sort_unstable_by_key", "8n", &mut cpu_sort.clone());
    }
    group.finish();
    print_table(&gpu, &config);
}

fn print_table(gpu: &Gpu, config: &PrimitiveConfig) {
    let medians: BTreeMap<(String, usize), f64> = SAMPLES
        .lock()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), median(v.clone())))
        .collect();
    let get = |op: &str, n: usize| medians.get(&(op.to_string(), n)).copied();
    println!(
        "\nprimitives on {} ({} timing); defaults {config:?}",
        gpu.describe(),
        if gpu.supports_timestamps() {
            "timestamp-query"
        } else {
            "wall-clock"
        }
    );
    println!(
        "ratio columns: medians of paired samples (each baseline run right after the operation)"
    );
    println!(
        "| operation | elements | ms | Melem/s | % of memcpy | % of kernel copy | x CPU sort |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let percent = |op: &str, n: usize, baseline: &str| match get(&ratio_key(op, baseline), n) {
        Some(r) => format!("{:.1}%", 100.0 * r),
        None if op == baseline => "100%".into(),
        None => "-".into(),
    };
    let rows = ROWS.lock().unwrap().clone();
    for (op, n, bytes) in rows {
        let Some(t) = get(&op, n) else { continue };
        let rate = if op.contains("copy") {
            let bytes_moved = if bytes == "8n" { 8 * n } else { 4 * n };
            format!("{:.1} GB/s", bytes_moved as f64 / t * 1e-9)
        } else {
            format!("{:.1}", n as f64 / t * 1e-6)
        };
        let vs_cpu = match get(&ratio_key(&op, "cpu sort_unstable_by_key"), n) {
            Some(r) => format!("{r:.2}"),
            None => "-".into(),
        };
        println!(
            "| {op} | {n} | {:.2} | {rate} | {} | {} | {vs_cpu} |",
            t * 1e3,
            percent(&op, n, &format!("copy {bytes} bytes")),
            percent(&op, n, &format!("kernel copy {bytes} bytes")),
        );
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
