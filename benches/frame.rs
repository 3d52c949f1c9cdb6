//! `cargo bench --bench frame`: whole frames of the built-in dynamic scene and the shared
//! scenes (`../shared/scenes`, skipped with a message when absent) at 256x256 and 1024x1024
//! (`GRIDRT_BENCH_SIZES=256,1024` overrides), then a per-pass table in the layout of the
//! paper's Table 1 (GPU milliseconds per pass from timestamp queries, median of the samples;
//! the shadow columns sum the frame's lights: "light grid" = fit + build of the light grids,
//! "shadow reorder" = Algorithm 1, "shadow trace"), and a table after the paper's Fig. 9:
//! shadow time of one point light moving away from the bunny (the built-in scene without
//! the shared scenes) along the line to its centroid, for r = 64, 128 and 256, at 256x256
//! (`GRIDRT_BENCH_FIG9=0` skips it). Frames trace one bounce of secondary rays, once with
//! IVW and once with EC (`GRIDRT_BENCH_SECONDARY=ivw` or `ec` keeps one): the uniform grid
//! build and the bounce columns ("bounce trace" = the secondary rays' closest hits, "bounce
//! shadows" = their shadow rays, any-hit by IVW in both) and the secondary rays traced.
//! Last, `--accel uniform` and `bvh` against the perspective grids for primary + shadow rays
//! on the same frames of every scene at 1024x1024 (`GRIDRT_BENCH_ACCEL_SIZE` overrides, 0
//! skips; `GRIDRT_BENCH_ACCEL_FRAMES` frames after a warm-up, default 3), with the ratio to
//! the grids and the counters that explain it.

/// Table columns: each sums the passes whose names start with it.
const COLUMNS: &[&str] = &[
    "triangle setup",
    "camera grid build",
    "primary trace",
    "light grid",
    "shadow reorder",
    "shadow trace",
    "shading",
    "uniform grid build",
    "bounce spawn",
    "bounce trace",
    "bounce shadows",
    "bounce shade",
];

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

use criterion::Criterion;
use glam::Vec3;
use gridrt::internals::shadow::ShadowOptions;
use gridrt::render::{Accel, FrameStats, RenderOptions, Renderer};
use gridrt::scene::Scene;
use gridrt::trace::Secondary;
use gridrt::Gpu;

type Samples = BTreeMap<(String, u32, String), Vec<FrameStats>>;
static SAMPLES: Mutex<Samples> = Mutex::new(BTreeMap::new());

fn scenes() -> Vec<(String, Scene)> {
    let mut scenes = vec![("built-in (dynamic)".to_string(), Scene::builtin())];
    // `GRIDRT_SCENES` overrides the folder (e.g. for a worktree beside no `shared/`).
    let shared = std::env::var_os("GRIDRT_SCENES")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes"));
    for file in [
        "bunny/bunny.obj",
        "dragon/dragon_203k.obj",
        "sibenik/sibenik.obj",
    ] {
        let path = shared.join(file);
        if !path.is_file() {
            eprintln!("skipping {file}: {} not found", path.display());
            continue;
        }
        match Scene::load(&path) {
            Ok(scene) => scenes.push((file.to_string(), scene)),
            Err(e) => eprintln!("skipping {file}: {e}"),
        }
    }
    scenes
}

fn bench(c: &mut Criterion) {
    let gpu = Gpu::new().expect("a GPU adapter");
    eprintln!("adapter: {}", gpu.describe());
    let sizes: Vec<u32> = std::env::var("GRIDRT_BENCH_SIZES")
        .map(|s| {
            s.split(',')
                .map(|x| x.trim().parse().expect("sizes are integers"))
                .collect()
        })
        .unwrap_or_else(|_| vec![256, 1024]);
    let scenes = scenes();
    let mut group = c.benchmark_group("frame");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500));
    let tracers: Vec<Secondary> = match std::env::var("GRIDRT_BENCH_SECONDARY").as_deref() {
        Ok("ivw") => vec![Secondary::Ivw],
        Ok("ec") => vec![Secondary::Ec],
        _ => vec![Secondary::Ivw, Secondary::Ec],
    };
    for (name, scene) in &scenes {
        for (&size, &secondary) in sizes
            .iter()
            .flat_map(|size| tracers.iter().map(move |t| (size, t)))
        {
            let tracer = format!("{secondary:?}").to_lowercase();
            let options = RenderOptions {
                width: size,
                height: size,
                secondary,
                ..Default::default()
            };
            let mut renderer = Renderer::new(&gpu, options).expect("renderer");
            let frames = scene.frame_count().max(1);
            let mut frame = 0;
            group.bench_function(format!("{name}/{size}/{tracer}"), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        // Animated scenes advance a frame per sample: the grids are rebuilt
                        // for new geometry every time, as in an animation.
                        let time = scene.frame_time(frame % frames);
                        frame += 1;
                        let stats = renderer.render(scene, time).expect("frame").stats;
                        let gpu_ms: f64 = stats.pass_ms.iter().map(|(_, ms)| ms).sum();
                        total += Duration::from_secs_f64(gpu_ms * 1e-3);
                        SAMPLES
                            .lock()
                            .unwrap()
                            .entry((name.clone(), size, tracer.clone()))
                            .or_default()
                            .push(stats);
                    }
                    total
                })
            });
        }
    }
    group.finish();
    print_table(&gpu);
    if std::env::var("GRIDRT_BENCH_FIG9").as_deref() != Ok("0") {
        let model = scenes
            .iter()
            .find(|(name, _)| name.starts_with("bunny"))
            .unwrap_or(&scenes[0]);
        print_light_distance_table(&gpu, &model.0, &model.1);
    }
    let accel_size = env_number("GRIDRT_BENCH_ACCEL_SIZE", 1024);
    if accel_size > 0 {
        let frames = env_number("GRIDRT_BENCH_ACCEL_FRAMES", 3).max(1);
        print_accel_table(&gpu, &scenes, accel_size, frames);
    }
}

fn env_number(name: &str, default: u32) -> u32 {
    std::env::var(name)
        .map(|s| s.trim().parse().expect("an integer"))
        .unwrap_or(default)
}

/// Stage columns of the accelerator table: each sums the passes whose names start with one
/// of its prefixes (the passes of all three accelerators).
const ACCEL_STAGES: &[(&str, &[&str])] = &[
    (
        "builds",
        &[
            "camera grid build",
            "light grid build",
            "uniform grid build",
            "lbvh build",
        ],
    ),
    ("primary trace", &["primary trace"]),
    (
        "shadow rays",
        &["light grid fit", "shadow reorder", "shadow rays"],
    ),
    ("shadow trace", &["shadow trace"]),
];

/// The paper's Table 1 comparison: each accelerator on the same frames of each scene, per
/// stage, with its time over the grids' (builds included, and traces alone).
fn print_accel_table(gpu: &Gpu, scenes: &[(String, Scene)], size: u32, frames: u32) {
    println!(
        "\nprimary + shadow rays per accelerator ({size}x{size}, median of {frames} frames) on {}",
        gpu.describe()
    );
    println!(
        "| scene | triangles | accel | {} ms | total ms | x grids | traces x grids | pairs | cells | tests/ray | shadow rays |",
        ACCEL_STAGES.iter().map(|(name, _)| *name).collect::<Vec<_>>().join(" ms | ")
    );
    println!(
        "|---|---:|---|{}---:|---:|---:|---:|---:|---:|---:|",
        "---:|".repeat(ACCEL_STAGES.len())
    );
    for (name, scene) in scenes {
        let mut grids: Option<(f64, f64)> = None;
        for accel in [Accel::Grids, Accel::Uniform, Accel::Bvh] {
            let options = RenderOptions {
                width: size,
                height: size,
                accel,
                ..Default::default()
            };
            let mut renderer = Renderer::new(gpu, options).expect("renderer");
            let count = scene.frame_count().max(1);
            let time = |k: u32| scene.frame_time(k as usize % count);
            // The warm-up sizes the buffers (and the walks' rounds).
            renderer.render(scene, time(0)).expect("frame");
            let samples: Vec<FrameStats> = (0..frames)
                .map(|k| renderer.render(scene, time(k)).expect("frame").stats)
                .collect();
            let stage = |prefixes: &[&str]| {
                median(
                    samples
                        .iter()
                        .map(|s| prefixes.iter().map(|p| pass_sum(s, p)).sum())
                        .collect(),
                )
            };
            let per_stage: Vec<f64> = ACCEL_STAGES.iter().map(|(_, p)| stage(p)).collect();
            let total: f64 = per_stage.iter().sum();
            let traces = per_stage[1] + per_stage[3];
            let (grid_total, grid_traces) = *grids.get_or_insert((total, traces));
            let last = samples.last().expect("one sample at least");
            let (pairs, cells) = match accel {
                Accel::Grids => (
                    u64::from(last.pairs)
                        + last
                            .lights
                            .iter()
                            .map(|l| u64::from(l.light_grid_pairs))
                            .sum::<u64>(),
                    u64::from(last.non_empty_cells)
                        + last
                            .lights
                            .iter()
                            .map(|l| u64::from(l.non_empty_light_cells))
                            .sum::<u64>(),
                ),
                Accel::Uniform => (
                    u64::from(last.uniform_grid_pairs),
                    u64::from(last.uniform_grid_cells),
                ),
                Accel::Bvh => (0, 0),
            };
            let tests = last.triangles_tested as f64 / f64::from(size * size);
            println!(
                "| {name} | {} | {accel:?} | {} | {total:.1} | {:.2} | {:.2} | {pairs} | {cells} | {tests:.1} | {} |",
                last.triangles,
                per_stage
                    .iter()
                    .map(|ms| format!("{ms:.1}"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                total / grid_total,
                traces / grid_traces,
                last.lights.iter().map(|l| l.shadow_rays).sum::<u32>(),
            );
        }
    }
}

/// Milliseconds of the passes whose names start with `prefix`.
fn pass_sum(stats: &FrameStats, prefix: &str) -> f64 {
    stats
        .pass_ms
        .iter()
        .filter(|(n, _)| n.starts_with(prefix))
        .map(|(_, ms)| ms)
        .sum()
}

/// The paper's Fig. 9: one point light at growing distances from the model's centroid.
fn print_light_distance_table(gpu: &Gpu, name: &str, scene: &Scene) {
    let corners = scene.world_triangles(scene.time_range.0);
    let points: Vec<Vec3> = corners
        .iter()
        .flatten()
        .copied()
        .filter(|p| p.is_finite())
        .collect();
    let centroid = points.iter().copied().sum::<Vec3>() / points.len().max(1) as f32;
    let radius = points
        .iter()
        .map(|p| p.distance(centroid))
        .fold(0.0f32, f32::max);
    let camera = scene.frame_inputs(scene.time_range.0).camera;
    // Above and beside the camera, so the model casts shadows the camera sees.
    let away = ((camera.eye - centroid).normalize() + Vec3::Y + Vec3::X * 0.5).normalize();
    println!(
        "\nshadow time vs light distance ({name}, 256x256, one point light) on {}",
        gpu.describe()
    );
    println!("| distance / radius | r | light grid ms | shadow reorder ms | shadow trace ms | shadow ms | rays | chunks | light-grid pairs |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in [64, 128, 256] {
        let options = RenderOptions {
            width: 256,
            height: 256,
            shadows: ShadowOptions {
                chunk_rays: r,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut renderer = Renderer::new(gpu, options).expect("renderer");
        for distance in [1.5f32, 3.0, 6.0, 12.0, 24.0, 48.0] {
            let mut lit = scene.clone();
            lit.add_point_light(centroid + away * (distance * radius), None);
            // The first frame warms the caches and sizes the grids.
            renderer.render(&lit, 0.0).expect("frame");
            let samples: Vec<FrameStats> = (0..3)
                .map(|_| renderer.render(&lit, 0.0).expect("frame").stats)
                .collect();
            let column =
                |prefix: &str| median(samples.iter().map(|s| pass_sum(s, prefix)).collect());
            let (grid, reorder, trace) = (
                column("light grid"),
                column("shadow reorder"),
                column("shadow trace"),
            );
            let light = samples[0].lights[0];
            println!(
                "| {distance} | {r} | {grid:.1} | {reorder:.1} | {trace:.1} | {:.1} | {} | {} | {} |",
                grid + reorder + trace,
                light.shadow_rays,
                light.chunks,
                light.light_grid_pairs,
            );
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn print_table(gpu: &Gpu) {
    let samples = SAMPLES.lock().unwrap();
    println!("\nframes on {}", gpu.describe());
    let passes = COLUMNS;
    println!(
        "| scene | triangles | size | secondary | {} | total ms | fps | pairs | non-empty cells | largest cell | tests/ray | secondary rays |",
        passes.join(" ms | ") + " ms"
    );
    println!(
        "|---|---:|---:|---|{}---:|---:|---:|---:|---:|---:|---:|",
        "---:|".repeat(passes.len())
    );
    for ((name, size, tracer), stats) in samples.iter() {
        let per_pass: Vec<f64> = passes
            .iter()
            .map(|p| {
                median(
                    stats
                        .iter()
                        .map(|s| {
                            s.pass_ms
                                .iter()
                                .filter(|(n, _)| n.starts_with(p))
                                .map(|(_, ms)| ms)
                                .sum()
                        })
                        .collect(),
                )
            })
            .collect();
        let total: f64 = per_pass.iter().sum();
        let last = stats.last().expect("one sample at least");
        let rays = f64::from(size * size);
        let tests = median(
            stats
                .iter()
                .map(|s| s.triangles_tested as f64 / rays)
                .collect(),
        );
        println!(
            "| {name} | {} | {size} | {tracer} | {} | {total:.1} | {:.1} | {} | {} | {} | {tests:.1} | {} |",
            last.triangles,
            per_pass
                .iter()
                .map(|ms| format!("{ms:.1}"))
                .collect::<Vec<_>>()
                .join(" | "),
            1e3 / total,
            last.pairs,
            last.non_empty_cells,
            last.largest_cell,
            last.bounce_rays.iter().sum::<u32>(),
        );
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
