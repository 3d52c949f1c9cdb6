//! `cargo bench --bench primary`: GPU camera-grid build and trace per frame, direct mapping
//! (k = 1) against indirect mapping (k = 2), on the shared scenes (`../shared/scenes`:
//! bunny 69k, dragon 203k, also from 35 model extents away so that it crowds a tile or two,
//! sibenik 75k; skipped with a note when absent) and a procedural
//! field of spheres, beside the brute-force kernels' ray-triangle tests per second on the same
//! device (the ceiling: the best rate of the staged and the direct kernel, each run once just
//! before and once just after each row's samples, since the machine's speed drifts). GPU times
//! come from timestamp queries where the adapter has them,
//! else from the wall clock around each submission. Prints a table after criterion's output.
//! `GRIDRT_BENCH_SIZES=256,1024` sets the square image sizes (default 256 and 1024),
//! `GRIDRT_SCENES=DIR` the scene folder (default `../shared/scenes`, which a worktree beside
//! the shared folder lacks) and `GRIDRT_BENCH_SCENES=bunny,dragon,dragon-far,sibenik,spheres`
//! which scenes to run (default all; `builtin` is the built-in scene mid-animation).
//! Slice spacings: every mapping with uniform slices, and the first (8x8 tiles, k = 1,
//! direct) also with geometric and adaptive ones, paired in the same run;
//! `GRIDRT_BENCH_SPACINGS=uniform,geometric,adaptive` picks them, `GRIDRT_BENCH_SLICES=4,8,32`
//! the slice counts (default 8) and `GRIDRT_BENCH_MAPPINGS=1` keeps only the first mapping.

mod common;

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::views::{builtin_mid_animation, Scene, View};
use common::{load_obj, scenes_root, sphere_field};
use criterion::Criterion;
use glam::Vec3;
use gridrt::internals::camera_grid::{
    GpuBruteForce, GpuCameraGrid, GpuGridConfig, GpuTriangles, GridInputs, GridParams,
    SliceSpacing, TraceVariant,
};
use gridrt::internals::reference::TriangleSet;
use gridrt::internals::timing::PassTimer;
use gridrt::Gpu;

const NEAR_CLIP: f32 = 1e-3;
/// Default slices per tile (`GRIDRT_BENCH_SLICES`).
const SLICES: u32 = 8;
/// (tile size, tiles per workgroup side, trace variant): direct mapping, and indirect mapping
/// with the same tiles and with the same workgroup size; the direct mapping also with the
/// staged trace, for the ratio of the two variants in one run.
const MAPPINGS: [(u32, u32, TraceVariant); 4] = [
    (8, 1, TraceVariant::Direct),
    (8, 1, TraceVariant::Staged),
    (8, 2, TraceVariant::Direct),
    (4, 2, TraceVariant::Direct),
];
/// Triangles of the brute-force ceiling measurement (every ray tests all of them).
const BRUTE_FORCE_TRIANGLES: usize = 512;
/// Its image side: the ceiling is measured around every row, so it must be quick (256x256
/// rays x 512 triangles: about 0.1-0.3 s a kernel here).
const CEILING_SIZE: u32 = 256;

/// (scene, size, tile size, k, variant, spacing, slices).
type SampleKey = (String, u32, u32, u32, &'static str, &'static str, u32);
/// Per [`SampleKey`]: build seconds, trace seconds.
type Samples = BTreeMap<SampleKey, Vec<(f64, f64)>>;
static SAMPLES: Mutex<Samples> = Mutex::new(BTreeMap::new());

fn scenes() -> Vec<Scene> {
    let root = scenes_root();
    let wanted = std::env::var("GRIDRT_BENCH_SCENES").ok();
    let wants = |name: &str| {
        wanted
            .as_ref()
            .map_or(true, |w| w.split(',').any(|w| w.trim() == name))
    };
    let mut scenes = Vec::new();
    // (name, file, eye inside, eye distance in model extents). "dragon-far" crowds the whole
    // model into a tile or two (at 256x256), so tiles are traced in several work items.
    for (name, file, inside, distance) in [
        ("bunny", "bunny/bunny.obj", false, 1.1),
        ("dragon", "dragon/dragon_203k.obj", false, 1.1),
        ("dragon-far", "dragon/dragon_203k.obj", false, 35.0),
        ("sibenik", "sibenik/sibenik.obj", true, 0.0),
    ] {
        if !wants(name) {
            continue;
        }
        let path = root.join(file);
        let Some(tris) = load_obj(&path) else {
            println!(
                "skipping {name}: {} not found or unreadable",
                path.display()
            );
            continue;
        };
        let set = TriangleSet::new(&tris, &vec![true; tris.len()]).expect("one flag per triangle");
        scenes.push(Scene {
            name: format!("{name} {}k", tris.len() / 1000),
            set,
            view: View::of_model(&tris, inside, distance),
        });
    }
    if wants("spheres") {
        let tris = sphere_field();
        scenes.push(Scene {
            name: format!("sphere field {}k", tris.len() / 1000),
            set: TriangleSet::new(&tris, &vec![false; tris.len()]).expect("one flag per triangle"),
            view: View::LookAt(Vec3::new(-5.0, 3.5, 7.0), Vec3::ZERO),
        });
    }
    if wants("builtin") {
        scenes.push(builtin_mid_animation());
    }
    scenes
}

/// A comma-separated list from `var`, or `default`.
fn list<T>(var: &str, default: Vec<T>, parse: impl Fn(&str) -> T) -> Vec<T> {
    std::env::var(var)
        .map(|s| s.split(',').map(|x| parse(x.trim())).collect())
        .unwrap_or(default)
}

fn spacing_named(name: &str) -> SliceSpacing {
    [
        SliceSpacing::Uniform,
        SliceSpacing::Geometric,
        SliceSpacing::Adaptive,
    ]
    .into_iter()
    .find(|s| s.name() == name)
    .unwrap_or_else(|| panic!("unknown slice spacing {name:?}"))
}

/// The (mapping, spacing) pairs to run: every mapping with uniform slices, the first also
/// with the other spacings asked for.
fn configurations() -> Vec<((u32, u32, TraceVariant), SliceSpacing)> {
    let spacings = list(
        "GRIDRT_BENCH_SPACINGS",
        vec![
            SliceSpacing::Uniform,
            SliceSpacing::Geometric,
            SliceSpacing::Adaptive,
        ],
        spacing_named,
    );
    let mappings = match std::env::var("GRIDRT_BENCH_MAPPINGS").as_deref() {
        Ok("1") => &MAPPINGS[..1],
        _ => &MAPPINGS[..],
    };
    let mut configs = Vec::new();
    for (i, &mapping) in mappings.iter().enumerate() {
        for &spacing in &spacings {
            if i == 0 || spacing == SliceSpacing::Uniform {
                configs.push((mapping, spacing));
            }
        }
    }
    configs
}

/// One frame's GPU (build, trace) seconds: two timed passes, or two timed submissions.
fn time_frame(
    gpu: &Gpu,
    timer: &mut PassTimer,
    grid: &mut GpuCameraGrid,
    inputs: GridInputs<'_>,
) -> (f64, f64) {
    if timer.is_gpu_timed() {
        let mut encoder = gpu.encoder("frame");
        {
            let mut pass = timer.begin_pass(&mut encoder, "build").unwrap();
            grid.record_build(gpu, &mut pass, inputs).unwrap();
        }
        {
            let mut pass = timer.begin_pass(&mut encoder, "trace").unwrap();
            grid.record_trace(gpu, &mut pass, inputs).unwrap();
        }
        timer.resolve(&mut encoder);
        gpu.submit_and_wait(encoder).unwrap();
        let passes = timer.read(gpu).unwrap().expect("GPU-timed");
        (passes[0].1 * 1e-3, passes[1].1 * 1e-3)
    } else {
        let wall = |grid: &mut GpuCameraGrid, build: bool| {
            let mut encoder = gpu.encoder("frame");
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                if build {
                    grid.record_build(gpu, &mut pass, inputs).unwrap();
                } else {
                    grid.record_trace(gpu, &mut pass, inputs).unwrap();
                }
            }
            let start = Instant::now();
            gpu.submit_and_wait(encoder).unwrap();
            start.elapsed().as_secs_f64()
        };
        let build = wall(grid, true);
        let trace = wall(grid, false);
        (build, trace)
    }
}

/// The brute-force kernels over the first triangles of the sphere field: the ceiling.
struct Ceiling {
    triangles: GpuTriangles,
    tracers: Vec<(TraceVariant, GpuBruteForce)>,
    /// Tests of one trace: pixels times triangles.
    tests: f64,
}

impl Ceiling {
    fn new(gpu: &Gpu, size: u32) -> Ceiling {
        let tris: Vec<[Vec3; 3]> = sphere_field()
            .into_iter()
            .take(BRUTE_FORCE_TRIANGLES)
            .collect();
        let set = TriangleSet::new(&tris, &vec![false; tris.len()]).unwrap();
        let projection = View::LookAt(Vec3::new(-5.0, 3.5, 7.0), Vec3::ZERO).projection(size);
        let tracers = [TraceVariant::Staged, TraceVariant::Direct]
            .into_iter()
            .map(|variant| {
                let tracer =
                    GpuBruteForce::new(gpu, size, size, NEAR_CLIP, set.len() as u32, variant)
                        .unwrap();
                tracer.set_projection(gpu, &projection).unwrap();
                (variant, tracer)
            })
            .collect();
        Ceiling {
            triangles: GpuTriangles::upload(gpu, &set).unwrap(),
            tracers,
            tests: f64::from(size) * f64::from(size) * tris.len() as f64,
        }
    }

    /// Tests per second of each kernel, one trace each.
    fn rates(&self, gpu: &Gpu, timer: &mut PassTimer) -> Vec<(TraceVariant, f64)> {
        self.tracers
            .iter()
            .map(|(variant, tracer)| {
                let mut encoder = gpu.encoder("brute force");
                {
                    let mut pass = timer.begin_pass(&mut encoder, "brute force").unwrap();
                    tracer
                        .record(gpu, &mut pass, self.triangles.inputs())
                        .unwrap();
                }
                timer.resolve(&mut encoder);
                let start = Instant::now();
                gpu.submit_and_wait(encoder).unwrap();
                let wall = start.elapsed().as_secs_f64();
                let seconds = match timer.read(gpu).unwrap() {
                    Some(p) => p[0].1 * 1e-3,
                    None => wall,
                };
                (*variant, self.tests / seconds)
            })
            .collect()
    }

    /// The faster kernel's rate.
    fn rate(&self, gpu: &Gpu, timer: &mut PassTimer) -> f64 {
        self.rates(gpu, timer)
            .into_iter()
            .map(|r| r.1)
            .fold(0.0, f64::max)
    }
}

struct Row {
    scene: String,
    triangles: usize,
    size: u32,
    tile_size: u32,
    k: u32,
    variant: &'static str,
    spacing: &'static str,
    slices: u32,
    pairs: u32,
    tests_per_ray: f64,
    hit_fraction: f64,
    /// The brute-force ceiling measured just before and just after the row's samples, the
    /// faster of the two (tests per second).
    ceiling: f64,
}

fn bench(c: &mut Criterion) {
    let gpu = Gpu::new().expect("a GPU adapter");
    let sizes: Vec<u32> = list("GRIDRT_BENCH_SIZES", vec![256, 1024], |x| {
        x.parse().expect("sizes are integers")
    });
    let slice_counts: Vec<u32> = list("GRIDRT_BENCH_SLICES", vec![SLICES], |x| {
        x.parse().expect("slice counts are integers")
    });
    eprintln!("adapter: {}", gpu.describe());
    let mut timer = PassTimer::new(&gpu, 2);
    let ceiling = Ceiling::new(&gpu, CEILING_SIZE);
    let mut group = c.benchmark_group("primary");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(2));
    let mut rows = Vec::new();
    let scenes = scenes();
    for scene in &scenes {
        let triangles = GpuTriangles::upload(&gpu, &scene.set).unwrap();
        for &size in &sizes {
            for (((tile_size, k, variant), spacing), slices) in configurations()
                .into_iter()
                .flat_map(|c| slice_counts.iter().map(move |&s| (c, s)))
            {
                let params = GridParams {
                    tile_size,
                    slice_count: slices,
                    spacing,
                    near_clip: NEAR_CLIP,
                };
                let mut grid = GpuCameraGrid::new(
                    &gpu,
                    GpuGridConfig {
                        width: size,
                        height: size,
                        params,
                        tiles_per_group: k,
                        triangle_capacity: scene.set.len() as u32,
                        pair_capacity: 4 * scene.set.len() as u32,
                    },
                )
                .unwrap();
                grid.set_trace_variant(&gpu, variant).unwrap();
                grid.set_projection(&gpu, &scene.view.projection(size))
                    .unwrap();
                // Warm-up frames until the capacities fit.
                loop {
                    time_frame(&gpu, &mut timer, &mut grid, triangles.inputs());
                    if !grid.grow_if_overflowed(&gpu).unwrap() {
                        break;
                    }
                }
                let key = (
                    scene.name.clone(),
                    size,
                    tile_size,
                    k,
                    variant.name(),
                    spacing.name(),
                    slices,
                );
                let id = format!(
                    "{}/{size}/s{tile_size}k{k}/{}/{}{slices}",
                    scene.name,
                    variant.name(),
                    spacing.name()
                );
                let ceiling_before = ceiling.rate(&gpu, &mut timer);
                group.bench_function(id, |b| {
                    b.iter_custom(|iters| {
                        let mut total = 0.0;
                        for _ in 0..iters {
                            let (build, trace) =
                                time_frame(&gpu, &mut timer, &mut grid, triangles.inputs());
                            SAMPLES
                                .lock()
                                .unwrap()
                                .entry(key.clone())
                                .or_default()
                                .push((build, trace));
                            total += build + trace;
                        }
                        Duration::from_secs_f64(total)
                    })
                });
                let ceiling_after = ceiling.rate(&gpu, &mut timer);
                let stats = grid.read_stats(&gpu).unwrap();
                let out = grid.read_trace(&gpu).unwrap();
                let rays = out.hits.len() as f64;
                rows.push(Row {
                    scene: scene.name.clone(),
                    triangles: scene.set.len(),
                    size,
                    tile_size,
                    k,
                    variant: variant.name(),
                    spacing: spacing.name(),
                    slices,
                    pairs: stats.pairs,
                    tests_per_ray: out
                        .triangles_tested
                        .iter()
                        .map(|&n| f64::from(n))
                        .sum::<f64>()
                        / rays,
                    hit_fraction: out.hits.iter().filter(|h| h.is_hit()).count() as f64 / rays,
                    ceiling: ceiling_before.max(ceiling_after),
                });
            }
        }
    }
    group.finish();
    let rates = ceiling.rates(&gpu, &mut timer);
    print_table(&gpu, &rows, &rates);
}

fn print_table(gpu: &Gpu, rows: &[Row], rates: &[(TraceVariant, f64)]) {
    let kernels: Vec<String> = rates
        .iter()
        .map(|(variant, rate)| format!("{} {:.1}", variant.name(), rate * 1e-6))
        .collect();
    let samples = SAMPLES.lock().unwrap();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "\nprimary rays on {} ({} timing)",
        gpu.describe(),
        if gpu.supports_timestamps() {
            "timestamp-query"
        } else {
            "wall-clock"
        }
    );
    println!(
        "brute-force ceiling, per row the faster kernel just before and just after its samples \
         ({CEILING_SIZE}x{CEILING_SIZE} rays x {BRUTE_FORCE_TRIANGLES} triangles; at the end: {} M tests/s)",
        kernels.join(", ")
    );
    println!("| scene | triangles | size | tile | k | trace | slices | build ms | trace ms | pairs | tests/ray | hit % | trace Mtests/s | ceiling Mtests/s | % of ceiling |");
    println!("|---|---:|---:|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for row in rows {
        let key = (
            row.scene.clone(),
            row.size,
            row.tile_size,
            row.k,
            row.variant,
            row.spacing,
            row.slices,
        );
        let Some(s) = samples.get(&key) else {
            continue;
        };
        let build = median(s.iter().map(|x| x.0).collect());
        let trace = median(s.iter().map(|x| x.1).collect());
        let tests = row.tests_per_ray * f64::from(row.size) * f64::from(row.size);
        let rate = tests / trace;
        println!(
            "| {} | {} | {} | {} | {} | {} | {} {} | {:.1} | {:.1} | {} | {:.1} | {:.0}% | {:.1} | {:.1} | {:.1}% |",
            row.scene,
            row.triangles,
            row.size,
            row.tile_size,
            row.k,
            row.variant,
            row.slices,
            row.spacing,
            build * 1e3,
            trace * 1e3,
            row.pairs,
            row.tests_per_ray,
            100.0 * row.hit_fraction,
            rate * 1e-6,
            row.ceiling * 1e-6,
            100.0 * rate / row.ceiling
        );
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
