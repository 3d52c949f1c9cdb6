//! `cargo bench --bench primitives`: scan, segmented scan, compaction and 32- and 18-bit
//! key-value radix sort at 1M, 4M and 16M elements, each beside two copies of the same input
//! bytes, the device's buffer copy (`copy_buffer_to_buffer`, a CPU memcpy on lavapipe) and the
//! fastest WGSL copy kernel found (`shaders/copy.wgsl`, the ceiling for a kernel), and Rust's
//! `sort_unstable_by_key` (the CPU baseline), all measured in the same run. GPU times come from timestamp queries where the adapter has them, else from
//! the wall clock around submit-and-wait. Prints a table after criterion's own output.
//! `GRIDRT_BENCH_SIZES=1048576,4194304` overrides the sizes.

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use criterion::Criterion;
use gridrt::internals::kernel::Kernel;
use gridrt::internals::primitives::{Compaction, RadixSort, Scan};
use gridrt::internals::timing::PassTimer;
use gridrt::Gpu;

/// Median seconds per (operation, size), filled by the measurements.
static MEDIANS: Mutex<BTreeMap<(String, usize), Vec<f64>>> = Mutex::new(BTreeMap::new());

fn record(op: &str, n: usize, seconds: f64) {
    MEDIANS
        .lock()
        .unwrap()
        .entry((op.to_string(), n))
        .or_default()
        .push(seconds);
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `encode` in one timed compute pass and returns its GPU time.
fn time_pass(gpu: &Gpu, timer: &mut PassTimer, encode: &dyn Fn(&mut wgpu::ComputePass<'_>)) -> f64 {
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
    let mut timer = PassTimer::new(&gpu, 1);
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
        let scan = Scan::exclusive(&gpu, n as u32).unwrap();
        let segmented = Scan::segmented(&gpu, n as u32).unwrap();
        let compaction = Compaction::new(&gpu, n as u32).unwrap();
        let sort32 = RadixSort::new(&gpu, n as u32, 32).unwrap();
        let sort18 = RadixSort::new(&gpu, n as u32, 18).unwrap();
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

        let mut measure = |name: &str, f: &mut dyn FnMut() -> f64| {
            group.bench_function(format!("{name}/{n}"), |bencher| {
                bencher.iter_custom(|iters| {
                    let mut total = 0.0;
                    for _ in 0..iters {
                        let s = f();
                        record(name, n, s);
                        total += s;
                    }
                    Duration::from_secs_f64(total)
                })
            });
        };
        measure("copy 4n bytes", &mut || {
            time_copy(&gpu, &a, &out, 4 * n as u64)
        });
        measure("copy 8n bytes", &mut || {
            time_copy(&gpu, &pair_bytes, &spare, 8 * n as u64)
        });
        for (name, group, words) in [
            ("kernel copy 4n bytes", &copy_4n, n),
            ("kernel copy 8n bytes", &copy_8n, 2 * n),
        ] {
            measure(name, &mut || {
                time_pass(&gpu, &mut timer, &|p| {
                    copy_kernel.dispatch_grid(
                        p,
                        group,
                        [copy_workgroups(words, copy_workgroup), 1, 1],
                    )
                })
            });
        }
        measure("scan", &mut || {
            time_pass(&gpu, &mut timer, &|p| {
                scan.record(&gpu, p, &a, None, &out, &len).unwrap()
            })
        });
        measure("segmented scan", &mut || {
            time_pass(&gpu, &mut timer, &|p| {
                segmented.record(&gpu, p, &a, Some(&b), &out, &len).unwrap()
            })
        });
        measure("compaction", &mut || {
            time_pass(&gpu, &mut timer, &|p| {
                compaction
                    .record(&gpu, p, &predicate, &len, &out, &count)
                    .unwrap()
            })
        });
        for (name, sort) in [("sort 32-bit", &sort32), ("sort 18-bit", &sort18)] {
            measure(name, &mut || {
                // Re-sorting sorted keys costs the same in an LSD sort: no reset needed.
                time_pass(&gpu, &mut timer, &|p| {
                    sort.record(&gpu, p, &sort_keys, &sort_values, &len)
                        .unwrap()
                })
            });
        }
        measure("cpu sort_unstable_by_key", &mut || {
            let mut pairs: Vec<(u32, u32)> = keys.iter().copied().zip(0..).collect();
            let start = Instant::now();
            pairs.sort_unstable_by_key(|p| p.0);
            std::hint::black_box(&pairs);
            start.elapsed().as_secs_f64()
        });
    }
    group.finish();
    print_table(&gpu, &sizes);
}

fn print_table(gpu: &Gpu, sizes: &[usize]) {
    let medians: BTreeMap<(String, usize), f64> = MEDIANS
        .lock()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), median(v.clone())))
        .collect();
    let get = |op: &str, n: usize| medians.get(&(op.to_string(), n)).copied();
    println!(
        "\nprimitives on {} ({} timing)",
        gpu.describe(),
        if gpu.supports_timestamps() {
            "timestamp-query"
        } else {
            "wall-clock"
        }
    );
    println!(
        "| operation | elements | ms | Melem/s | % of memcpy | % of kernel copy | x CPU sort |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for &n in sizes {
        let cpu = get("cpu sort_unstable_by_key", n);
        for (op, bytes) in [
            ("scan", "4n"),
            ("segmented scan", "8n"),
            ("compaction", "4n"),
            ("sort 32-bit", "8n"),
            ("sort 18-bit", "8n"),
            ("cpu sort_unstable_by_key", "8n"),
        ] {
            let copy = get(&format!("copy {bytes} bytes"), n);
            let kernel = get(&format!("kernel copy {bytes} bytes"), n);
            let (Some(t), Some(c), Some(k)) = (get(op, n), copy, kernel) else {
                continue;
            };
            let vs_cpu = match (op.starts_with("sort"), cpu) {
                (true, Some(cpu)) => format!("{:.2}", cpu / t),
                _ => "-".into(),
            };
            println!(
                "| {op} | {n} | {:.2} | {:.1} | {:.1}% | {:.1}% | {vs_cpu} |",
                t * 1e3,
                n as f64 / t * 1e-6,
                100.0 * c / t,
                100.0 * k / t
            );
        }
        if let (Some(c), Some(k)) = (get("copy 4n bytes", n), get("kernel copy 4n bytes", n)) {
            println!(
                "| memcpy 4n bytes (baseline) | {n} | {:.2} | {:.1} GB/s | 100% | {:.1}% | - |",
                c * 1e3,
                4.0 * n as f64 / c * 1e-9,
                100.0 * k / c
            );
            println!(
                "| kernel copy 4n bytes (baseline) | {n} | {:.2} | {:.1} GB/s | {:.1}% | 100% | - |",
                k * 1e3,
                4.0 * n as f64 / k * 1e-9,
                100.0 * c / k
            );
        }
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
