//! `cargo bench --bench frame`: whole frames of the built-in dynamic scene and the shared
//! scenes (`../shared/scenes`, skipped with a message when absent) at 256x256 and 1024x1024
//! (`GRIDRT_BENCH_SIZES=256,1024` overrides), then a per-pass table in the layout of the
//! paper's Table 1 (GPU milliseconds per pass from timestamp queries, median of the samples;
//! the shadow columns sum the frame's lights: "light grid" = fit + build of the light grids,
//! "shadow reorder" = Algorithm 1, "shadow trace"), and a table after the paper's Fig. 9:
//! shadow time of one point light moving away from the bunny (the built-in scene without
//! the shared scenes) along the line to its centroid, for r = 64, 128 and 256, at 256x256
//! (`GRIDRT_BENCH_FIG9=0` skips it).

/// Table columns: each sums the passes whose names start with it.
const COLUMNS: &[&str] = &[
    "triangle setup",
    "camera grid build",
    "primary trace",
    "light grid",
    "shadow reorder",
    "shadow trace",
    "shading",
];

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

use criterion::Criterion;
use glam::Vec3;
use gridrt::internals::shadow::ShadowOptions;
use gridrt::render::{FrameStats, RenderOptions, Renderer};
use gridrt::scene::Scene;
use gridrt::Gpu;

type Samples = BTreeMap<(String, u32), Vec<FrameStats>>;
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
    for (name, scene) in &scenes {
        for &size in &sizes {
            let options = RenderOptions {
                width: size,
                height: size,
                ..Default::default()
            };
            let mut renderer = Renderer::new(&gpu, options).expect("renderer");
            let frames = scene.frame_count().max(1);
            let mut frame = 0;
            group.bench_function(format!("{name}/{size}"), |b| {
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
                            .entry((name.clone(), size))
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
        "| scene | triangles | size | {} | total ms | fps | pairs | non-empty cells | largest cell | tests/ray |",
        passes.join(" ms | ") + " ms"
    );
    println!(
        "|---|---:|---:|{}---:|---:|---:|---:|---:|---:|",
        "---:|".repeat(passes.len())
    );
    for ((name, size), stats) in samples.iter() {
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
            "| {name} | {} | {size} | {} | {total:.1} | {:.1} | {} | {} | {} | {tests:.1} |",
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
        );
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
