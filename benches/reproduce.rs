//! `cargo bench --bench reproduce`: the paper's comparisons on this machine's adapter, written
//! as markdown tables (printed and saved to `reproduce.md`) and plots (SVG, heat maps as PNG)
//! in `GRIDRT_REPRO_OUT` (default `target/reproduce`).
//!
//! Every scene is measured on one frame, the same for every structure: the renderer's frame
//! (per-pass GPU timestamps, `FrameStats::pass_ms`) gives the perspective grids' stages; its
//! primary hits give the rays the other structures trace, built on the CPU: the pixel rays,
//! the shadow rays of `reference::shadow` (same offset origins, towards each light of the
//! scene) and mirror reflections about the hit triangles' geometric normals. Over the same
//! triangle setup (`Tracer::load_scene`) the uniform grid (`UniformGrid`: build, IVW, EC) and
//! the LBVH (`LbvhBuild`, `LbvhTracer`) are built and trace those rays, each pass timed with
//! GPU timestamps (`PassTimer`; wall clock around submit-and-wait where the adapter has none).
//!
//! - Table 1: per stage, perspective grids against the uniform grid, with speedups.
//! - Fig. 10: primary, shadow and reflection passes, grids against the LBVH, builds included.
//! - Fig. 11: build times of camera grid, light grid, uniform grid and LBVH over the dragons
//!   (`dragon_*.obj`, every size present), log-log slopes.
//! - Fig. 9: shadow time of one point light moving away from the bunny (the built-in scene
//!   without the shared scenes), r = 64, 128, 256.
//! - Fig. 2: triangles tested per primary ray, one PNG per scene.
//! - Counters: pairs, tests per ray, cells and nodes visited (CPU walks of the GPU-built
//!   uniform grid and LBVH over a sample of the same rays).
//!
//! Knobs: `GRIDRT_SCENES` (scene folder, default `../shared/scenes`), `GRIDRT_REPRO_SIZE`
//! (square image, default 1024), `GRIDRT_REPRO_SAMPLES` (timed repetitions after a warm-up,
//! median, default 3), `GRIDRT_REPRO_SCENES` (comma list among `builtin`, `bunny`,
//! `dragon_11k`, `dragon_48k`, `dragon_203k`, ..., `sibenik`, `cornell`; default all),
//! `GRIDRT_REPRO_FIG9_SIZE` (default 256), `GRIDRT_REPRO_DISTANCES` (Fig. 9's light distances
//! in bounding radii, default `1.5,3,6,12,24,48`), `GRIDRT_REPRO_EC=0` (skips EC, the slow
//! tracer on CPU adapters), `GRIDRT_REPRO_COUNT_RAYS` (rays per kind walked on the CPU for the
//! counters, default 4096). Quick run on a CPU adapter: `GRIDRT_REPRO_SIZE=256
//! GRIDRT_REPRO_SAMPLES=1 cargo bench --bench reproduce`.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use common::report::{log_log_slope, median, ms, ratio, today, Table};
use common::scenes_root;
use common::walk::{Walk, Walker};
use glam::Vec3;
use gridrt::internals::camera_grid::{GridInputs, Projection};
use gridrt::internals::lbvh::cpu::CpuLbvh;
use gridrt::internals::lbvh::{LbvhBuild, LbvhTracer};
use gridrt::internals::reference::shadow::{
    offset_ray_origin, shadow_ray, surface_point, unit_normal, SHADOW_T_MAX,
};
use gridrt::internals::reference::{CullMode, RayHit};
use gridrt::internals::shadow::ShadowOptions;
use gridrt::internals::timing::PassTimer;
use gridrt::internals::uniform_grid::ivw::{TraceQuery, DEFAULT_STEP_BUDGET};
use gridrt::internals::uniform_grid::RayBatch;
use gridrt::internals::uniform_grid::{EcTracer, IvwTracer, Ray};
use gridrt::render::{Frame, FrameStats, Readback, RenderOptions, Renderer};
use gridrt::scene::{GpuLight, Scene};
use gridrt::trace::{Secondary, Tracer, TracerOptions, EC_BATCH_RAYS};
use gridrt::Gpu;
use plotters::prelude::*;

type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// What a run measures, from the environment.
struct Config {
    size: u32,
    samples: usize,
    scenes: Option<Vec<String>>,
    out: PathBuf,
    fig9_size: u32,
    distances: Vec<f32>,
    ec: bool,
    count_rays: usize,
}

impl Config {
    fn from_env() -> Config {
        let var = |name: &str| std::env::var(name).ok().filter(|s| !s.trim().is_empty());
        let number = |name: &str, default: usize| {
            var(name).map_or(default, |s| {
                s.trim()
                    .parse()
                    .unwrap_or_else(|_| panic!("{name}={s:?} is not a whole number"))
            })
        };
        let list = |name: &str| {
            var(name).map(|s| {
                s.split(',')
                    .map(|x| x.trim().to_string())
                    .collect::<Vec<_>>()
            })
        };
        let distances =
            list("GRIDRT_REPRO_DISTANCES").map_or(vec![1.5, 3.0, 6.0, 12.0, 24.0, 48.0], |items| {
                items
                    .iter()
                    .map(|d| {
                        d.parse()
                            .unwrap_or_else(|_| panic!("GRIDRT_REPRO_DISTANCES: {d:?}"))
                    })
                    .collect()
            });
        Config {
            size: number("GRIDRT_REPRO_SIZE", 1024).max(1) as u32,
            samples: number("GRIDRT_REPRO_SAMPLES", 3).max(1),
            scenes: list("GRIDRT_REPRO_SCENES"),
            out: var("GRIDRT_REPRO_OUT").map_or_else(
                || Path::new(env!("CARGO_MANIFEST_DIR")).join("target/reproduce"),
                PathBuf::from,
            ),
            fig9_size: number("GRIDRT_REPRO_FIG9_SIZE", 256).max(1) as u32,
            distances,
            ec: var("GRIDRT_REPRO_EC").as_deref() != Some("0"),
            count_rays: number("GRIDRT_REPRO_COUNT_RAYS", 4096),
        }
    }

    fn wants(&self, key: &str) -> bool {
        self.scenes
            .as_ref()
            .map_or(true, |keys| keys.iter().any(|k| k == key))
    }
}

/// A scene of the run and the time of the frame measured.
struct Entry {
    key: String,
    name: String,
    scene: Scene,
    time: f32,
    dragon: bool,
}

fn scenes(config: &Config) -> Vec<Entry> {
    let mut entries = Vec::new();
    if config.wants("builtin") {
        let scene = Scene::builtin();
        // Mid-animation: the shattering mesh has spread its triangles through the room.
        let time = scene.frame_time(scene.frame_count() / 2);
        entries.push(Entry {
            key: "builtin".into(),
            name: "built-in (dynamic)".into(),
            scene,
            time,
            dragon: false,
        });
    }
    let root = scenes_root();
    let mut files = vec![("bunny".to_string(), root.join("bunny/bunny.obj"), false)];
    let mut dragons: Vec<PathBuf> = std::fs::read_dir(root.join("dragon"))
        .map(|dir| {
            dir.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.extension().is_some_and(|x| x == "obj")
                        && p.file_stem()
                            .is_some_and(|s| s.to_string_lossy().starts_with("dragon_"))
                })
                .collect()
        })
        .unwrap_or_default();
    // By size: the file's bytes follow its triangles.
    dragons.sort_by_key(|p| std::fs::metadata(p).map_or(0, |m| m.len()));
    for path in dragons {
        let key = path.file_stem().unwrap().to_string_lossy().to_string();
        files.push((key, path, true));
    }
    files.push(("sibenik".into(), root.join("sibenik/sibenik.obj"), false));
    files.push((
        "cornell".into(),
        root.join("cornell/CornellBox-Original.obj"),
        false,
    ));
    for (key, path, dragon) in files {
        if !config.wants(&key) {
            continue;
        }
        if !path.is_file() {
            println!("skipping {key}: {} not found", path.display());
            continue;
        }
        match Scene::load(&path) {
            Ok(scene) => entries.push(Entry {
                name: key.replace('_', " "),
                key,
                time: scene.time_range.0,
                scene,
                dragon,
            }),
            Err(e) => println!("skipping {key}: {e}"),
        }
    }
    entries
}

/// Median milliseconds of the passes `record` opens through the timer, over `samples`
/// submissions after a warm-up: GPU timestamps, or the wall clock around submit-and-wait.
fn time_gpu(
    gpu: &Gpu,
    samples: usize,
    passes: u32,
    mut record: impl FnMut(&mut wgpu::CommandEncoder, &mut PassTimer),
) -> f64 {
    let mut timer = PassTimer::new(gpu, passes);
    let mut times = Vec::new();
    for sample in 0..=samples {
        let mut encoder = gpu.encoder("reproduce");
        record(&mut encoder, &mut timer);
        timer.resolve(&mut encoder);
        let start = Instant::now();
        gpu.submit_and_wait(encoder).expect("submission");
        let wall = start.elapsed().as_secs_f64() * 1e3;
        let timed = timer.read(gpu).expect("timestamps");
        if sample > 0 {
            times.push(timed.map_or(wall, |p| p.iter().map(|(_, ms)| ms).sum()));
        }
    }
    median(times)
}

/// Milliseconds of the frame's passes whose names start with `prefix`.
fn pass_sum(stats: &FrameStats, prefix: &str) -> f64 {
    stats
        .pass_ms
        .iter()
        .filter(|(n, _)| n.starts_with(prefix))
        .map(|(_, ms)| ms)
        .sum()
}

/// The rays of one frame, built on the CPU from its primary hits.
struct FrameRays {
    primary: Vec<Ray>,
    /// One per (hit pixel, light that reaches it), with whether the frame's mask has the
    /// light occluded there.
    shadow: Vec<Ray>,
    shadow_occluded_in_frame: Vec<bool>,
    reflection: Vec<Ray>,
    /// Per primary ray, the frame's triangle (`u32::MAX` for a miss).
    frame_prims: Vec<u32>,
}

fn frame_rays(entry: &Entry, size: u32, frame: &Frame, triangles: &[[Vec3; 3]]) -> FrameRays {
    let inputs = entry.scene.frame_inputs(entry.time);
    let projection = inputs
        .camera
        .with_resolution(size, size)
        .projection()
        .expect("the scene's camera");
    let lights: Vec<GpuLight> = inputs.lights.iter().map(|l| l.to_gpu()).collect();
    let eye = projection.eye();
    let mut rays = FrameRays {
        primary: Vec::new(),
        shadow: Vec::new(),
        shadow_occluded_in_frame: Vec::new(),
        reflection: Vec::new(),
        frame_prims: frame.aovs.prim.clone(),
    };
    for y in 0..size {
        for x in 0..size {
            let pixel = (y * size + x) as usize;
            let view = projection.pixel_ray(x, y);
            rays.primary.push(Ray {
                origin: eye.to_array(),
                t_min: 0.0,
                direction: view.to_array(),
                t_max: f32::INFINITY,
            });
            let prim = frame.aovs.prim[pixel];
            let Some(&corners) = triangles.get(prim as usize) else {
                continue;
            };
            let [u, v] = frame.aovs.barycentric[pixel];
            for (index, light) in lights.iter().enumerate() {
                if let Some(ray) = shadow_ray(corners, u, v, view, light) {
                    rays.shadow.push(Ray {
                        origin: ray.origin.to_array(),
                        t_min: 0.0,
                        direction: ray.to_light.to_array(),
                        t_max: SHADOW_T_MAX,
                    });
                    rays.shadow_occluded_in_frame
                        .push(!frame.aovs.light_sees(pixel, index as u32));
                }
            }
            let mut normal = unit_normal(corners);
            if normal.dot(view) > 0.0 {
                normal = -normal;
            }
            if normal.is_finite() {
                let point = surface_point(corners, u, v);
                let mirror = view - normal * (2.0 * view.dot(normal));
                rays.reflection.push(Ray {
                    origin: offset_ray_origin(point, normal).to_array(),
                    t_min: 0.0,
                    direction: mirror.to_array(),
                    t_max: f32::INFINITY,
                });
            }
        }
    }
    rays
}

/// A ray batch on the GPU, with room for its results.
struct GpuRays {
    count: u32,
    rays: wgpu::Buffer,
    count_buffer: wgpu::Buffer,
    hits: wgpu::Buffer,
}

impl GpuRays {
    fn upload(gpu: &Gpu, rays: &[Ray]) -> Option<GpuRays> {
        if rays.is_empty() {
            return None;
        }
        let none = wgpu::BufferUsages::empty();
        Some(GpuRays {
            count: rays.len() as u32,
            rays: gpu.upload("rays", rays, none).expect("ray upload"),
            count_buffer: gpu
                .upload("ray count", &[rays.len() as u32], none)
                .expect("count upload"),
            hits: gpu
                .storage_buffer("hits", 16 * rays.len() as u64, none)
                .expect("hit buffer"),
        })
    }
}

/// Milliseconds and results of one trace; the time is `None` where nothing was traced.
#[derive(Default)]
struct Traced {
    ms: Option<f64>,
    hits: Vec<RayHit>,
}

/// The perspective grids' stages, from the renderer's timestamps.
struct GridTimes {
    camera_build: f64,
    primary_trace: f64,
    /// Shadow rays from the primary hits, their compaction and the fitted window: work
    /// the other tracers are spared here, as they are handed the rays.
    light_fit: f64,
    light_build: f64,
    shadow_reorder: f64,
    shadow_trace: f64,
}

impl GridTimes {
    fn primary(&self) -> f64 {
        self.camera_build + self.primary_trace
    }
    /// Light grid build, reorder and trace: the passes after the rays exist.
    fn shadow(&self) -> f64 {
        self.light_build + self.shadow_reorder + self.shadow_trace
    }
}

/// The uniform grid's build and its traces of the frame's rays.
struct UniformTimes {
    build: f64,
    primary: Traced,
    shadow: Traced,
    reflection: Traced,
    reflection_ec: Traced,
    ec_pairs: u64,
    dims: [u32; 3],
    pairs: u32,
}

struct LbvhTimes {
    build: f64,
    /// The built tree, read back for the counting walks.
    tree: CpuLbvh,
    primary: Traced,
    shadow: Traced,
    reflection: Traced,
}

/// Per ray kind, what a CPU walk over the GPU-built structures visited (means per ray).
#[derive(Default, Clone, Copy)]
struct WalkCounts {
    grid_cells: f64,
    grid_tests: f64,
    bvh_nodes: f64,
    bvh_tests: f64,
    sampled: usize,
    /// Sampled rays whose CPU walk found another triangle (or flag) than IVW on the GPU.
    grid_unlike_gpu: usize,
    /// The same against the GPU LBVH.
    bvh_unlike_gpu: usize,
}

struct Measured {
    name: String,
    triangles: u32,
    dragon: bool,
    grids: GridTimes,
    uniform: UniformTimes,
    lbvh: LbvhTimes,
    stats: FrameStats,
    rays: FrameRays,
    heat: Vec<u32>,
    primary_counts: WalkCounts,
    shadow_counts: WalkCounts,
    reflection_counts: WalkCounts,
}

fn measure_scene(gpu: &Gpu, config: &Config, entry: &Entry) -> Measured {
    let size = config.size;
    let started = Instant::now();
    let options = RenderOptions {
        width: size,
        height: size,
        ..Default::default()
    };
    let mut renderer = Renderer::new(gpu, options).expect("renderer");
    // The first frame sizes every buffer and brings back the hits the other rays start from.
    let frame = renderer.render(&entry.scene, entry.time).expect("frame");
    renderer.set_readback(Readback {
        heat: true,
        ..Readback::NONE
    });
    let samples: Vec<FrameStats> = (0..config.samples)
        .map(|_| {
            renderer
                .render(&entry.scene, entry.time)
                .expect("frame")
                .stats
        })
        .collect();
    let column = |prefix: &str| median(samples.iter().map(|s| pass_sum(s, prefix)).collect());
    let grids = GridTimes {
        camera_build: column("camera grid build"),
        primary_trace: column("primary trace"),
        light_fit: column("light grid fit"),
        light_build: column("light grid build"),
        shadow_reorder: column("shadow reorder"),
        shadow_trace: column("shadow trace"),
    };
    drop(renderer);

    let triangles = entry.scene.world_triangles(entry.time);
    let rays = frame_rays(entry, size, &frame, &triangles);
    let mut tracer = Tracer::new(
        gpu,
        TracerOptions {
            secondary: Secondary::Ivw,
            cull_back_faces: true,
            ..Default::default()
        },
    )
    .expect("tracer");
    tracer
        .load_scene(&entry.scene, entry.time)
        .expect("uniform grid");
    let uploads = [&rays.primary, &rays.shadow, &rays.reflection].map(|r| GpuRays::upload(gpu, r));
    let uniform = uniform_grid_times(gpu, config, &tracer, &uploads, &rays.reflection);
    let lbvh = lbvh_times(gpu, config, &tracer, &uploads);
    let walker = Walker {
        info: tracer.grid_stats().expect("grid stats").info,
        cells: tracer.grid().read_cells(gpu).expect("grid cells"),
        tree: lbvh.tree.clone(),
        triangles: &triangles,
        double_sided: double_sided(&entry.scene),
    };
    let front = CullMode::SingleSidedBackFaces;
    let primary_counts = walk_counts(
        &walker,
        &rays.primary,
        [&uniform.primary, &lbvh.primary],
        false,
        front,
        config,
    );
    let shadow_counts = walk_counts(
        &walker,
        &rays.shadow,
        [&uniform.shadow, &lbvh.shadow],
        true,
        CullMode::None,
        config,
    );
    let reflection_counts = walk_counts(
        &walker,
        &rays.reflection,
        [&uniform.reflection, &lbvh.reflection],
        false,
        front,
        config,
    );
    let measured = Measured {
        name: entry.name.clone(),
        triangles: frame.stats.triangles,
        dragon: entry.dragon,
        grids,
        primary_counts,
        shadow_counts,
        reflection_counts,
        uniform,
        lbvh,
        stats: samples.last().cloned().unwrap_or(frame.stats),
        heat: frame.aovs.heat,
        rays,
    };
    println!(
        "{}: measured in {:.0} s",
        entry.name,
        started.elapsed().as_secs_f64()
    );
    measured
}

fn uniform_grid_times(
    gpu: &Gpu,
    config: &Config,
    tracer: &Tracer<'_>,
    uploads: &[Option<GpuRays>; 3],
    reflection: &[Ray],
) -> UniformTimes {
    let (grid, setup) = (tracer.grid(), tracer.setup());
    let build = time_gpu(gpu, config.samples, 1, |encoder, timer| {
        let mut pass = timer.begin_pass(encoder, "uniform grid build").unwrap();
        grid.record(gpu, &mut pass, setup)
            .expect("uniform grid build");
    });
    let stats = tracer.grid_stats().expect("grid stats");
    let dims = stats.info.dims;
    // A walk crosses at most the sum of the dims in cells and tests each pair at most once.
    let steps = u64::from(dims[0] + dims[1] + dims[2] + 3) + u64::from(stats.pairs);
    let rounds = (steps.div_ceil(u64::from(DEFAULT_STEP_BUDGET)) + 1) as u32;
    let ivw = |set: &Option<GpuRays>, any_hit: bool, cull_back_faces: bool| {
        let Some(set) = set else {
            return Traced::default();
        };
        let walker = IvwTracer::new(gpu, set.count, DEFAULT_STEP_BUDGET).expect("IVW tracer");
        let query = TraceQuery {
            any_hit,
            cull_back_faces,
            cull_front_faces: false,
        };
        let ms = time_gpu(gpu, config.samples, 1, |encoder, timer| {
            let mut pass = timer.begin_pass(encoder, "ivw").unwrap();
            walker
                .record(
                    gpu, &mut pass, grid, setup, &set.rays, &set.hits, set.count, query, rounds,
                )
                .expect("IVW trace");
        });
        let left = gpu
            .read_buffer::<u32>(walker.remaining(rounds), 1)
            .expect("IVW rays left")[0];
        assert_eq!(left, 0, "IVW rays still walking after {rounds} rounds");
        Traced {
            ms: Some(ms),
            hits: gpu
                .read_buffer(&set.hits, set.count as usize)
                .expect("hits"),
        }
    };
    let mut ec_pairs = 0;
    let reflection_ec = if config.ec {
        ec_trace(gpu, config, tracer, reflection, &mut ec_pairs)
    } else {
        Traced::default()
    };
    UniformTimes {
        build,
        // Single-sided triangles are seen from the front only, as in the renderer; shadow
        // rays, like the LBVH's any hit, stop at any triangle from either side.
        primary: ivw(&uploads[0], false, true),
        shadow: ivw(&uploads[1], true, false),
        reflection: ivw(&uploads[2], false, true),
        reflection_ec,
        ec_pairs,
        dims,
        pairs: stats.pairs,
    }
}

/// EC over batches of [`EC_BATCH_RAYS`] rays (its (cell, ray) pairs must fit one binding),
/// each batch its own submission (the tracer's parameters are written per batch).
fn ec_trace(
    gpu: &Gpu,
    config: &Config,
    tracer: &Tracer<'_>,
    rays: &[Ray],
    pairs: &mut u64,
) -> Traced {
    if rays.is_empty() {
        return Traced::default();
    }
    let (grid, setup) = (tracer.grid(), tracer.setup());
    let batch_rays = EC_BATCH_RAYS.min(rays.len() as u32);
    let mut ec = EcTracer::new(gpu, grid, batch_rays, batch_rays * 16).expect("EC tracer");
    let query = TraceQuery {
        any_hit: false,
        cull_back_faces: true,
        cull_front_faces: false,
    };
    let mut total = 0.0;
    let mut hits = Vec::with_capacity(rays.len());
    for batch in rays.chunks(batch_rays as usize) {
        let set = GpuRays::upload(gpu, batch).expect("a non-empty batch");
        // Grow until the batch's pairs fit, then time it.
        loop {
            let mut encoder = gpu.encoder("ec sizing");
            encoder.clear_buffer(ec.overflow_buffer(), 0, None);
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                ec.record(
                    gpu, &mut pass, grid, setup, &set.rays, &set.hits, set.count, query,
                )
                .expect("EC trace");
            }
            gpu.submit_and_wait(encoder).expect("EC submission");
            let needed = gpu
                .read_buffer::<u32>(ec.overflow_buffer(), 1)
                .expect("EC overflow")[0];
            if needed == 0 {
                break;
            }
            ec = ec.grow_for(gpu, grid, needed).expect("EC growth");
        }
        *pairs += u64::from(ec.read_pair_count(gpu).expect("EC pairs"));
        total += time_gpu(gpu, config.samples, 1, |encoder, timer| {
            let mut pass = timer.begin_pass(encoder, "ec").unwrap();
            ec.record(
                gpu, &mut pass, grid, setup, &set.rays, &set.hits, set.count, query,
            )
            .expect("EC trace");
        });
        hits.extend(
            gpu.read_buffer::<RayHit>(&set.hits, batch.len())
                .expect("hits"),
        );
    }
    Traced {
        ms: Some(total),
        hits,
    }
}

/// Per triangle, whether its material is double-sided (missing materials are).
fn double_sided(scene: &Scene) -> Vec<bool> {
    scene
        .geometry
        .triangles
        .iter()
        .map(|t| {
            scene
                .materials
                .get(t.material as usize)
                .map_or(true, |m| m.double_sided)
        })
        .collect()
}

fn setup_inputs<'a>(tracer: &'a Tracer<'_>) -> GridInputs<'a> {
    let setup = tracer.setup();
    GridInputs {
        vertices: setup.triangle_vertices(),
        triangle_flags: setup.triangle_flags(),
        triangle_count: setup.triangle_count_buffer(),
    }
}

fn built_lbvh(gpu: &Gpu, tracer: &Tracer<'_>) -> LbvhBuild {
    let inputs = setup_inputs(tracer);
    let mut bvh = LbvhBuild::new(gpu, tracer.setup().triangle_count()).expect("LBVH");
    loop {
        let mut encoder = gpu.encoder("lbvh");
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            bvh.record(gpu, &mut pass, inputs).expect("LBVH build");
        }
        gpu.submit_and_wait(encoder).expect("LBVH submission");
        if !bvh.grow_if_overflowed(gpu).expect("LBVH overflow") {
            return bvh;
        }
    }
}

fn lbvh_times(
    gpu: &Gpu,
    config: &Config,
    tracer: &Tracer<'_>,
    uploads: &[Option<GpuRays>; 3],
) -> LbvhTimes {
    let inputs = setup_inputs(tracer);
    let bvh = built_lbvh(gpu, tracer);
    let build = time_gpu(gpu, config.samples, 1, |encoder, timer| {
        let mut pass = timer.begin_pass(encoder, "lbvh build").unwrap();
        bvh.record(gpu, &mut pass, inputs).expect("LBVH build");
    });
    let capacity = uploads.iter().flatten().map(|s| s.count).max().unwrap_or(1);
    let mut walker = LbvhTracer::new(gpu, capacity).expect("LBVH tracer");
    let mut trace = |set: &Option<GpuRays>, any_hit: bool| {
        let Some(set) = set else {
            return Traced::default();
        };
        let batch = RayBatch {
            rays: &set.rays,
            ray_count: &set.count_buffer,
        };
        let record = |walker: &mut LbvhTracer, pass: &mut wgpu::ComputePass<'_>| {
            if any_hit {
                walker.record_any_hit(gpu, pass, &bvh, inputs, batch)
            } else {
                let cull = CullMode::SingleSidedBackFaces;
                walker.record_closest_hit(gpu, pass, &bvh, inputs, batch, cull)
            }
            .expect("LBVH trace")
        };
        let mut ms = 0.0;
        // A stack that overflowed grows and the trace is timed again.
        for _ in 0..4 {
            ms = time_gpu(gpu, config.samples, 1, |encoder, timer| {
                let mut pass = timer.begin_pass(encoder, "lbvh trace").unwrap();
                record(&mut walker, &mut pass);
            });
            if !walker.grow_if_overflowed(gpu).expect("LBVH overflow") {
                break;
            }
        }
        let hits = if any_hit {
            let occluded = walker
                .read_occluded(gpu, set.count as usize)
                .expect("occluded");
            occluded
                .iter()
                .map(|&o| RayHit {
                    t: if o { 0.0 } else { f32::INFINITY },
                    triangle: if o { 0 } else { u32::MAX },
                    u: 0.0,
                    v: 0.0,
                })
                .collect()
        } else {
            walker.read_hits(gpu, set.count as usize).expect("hits")
        };
        Traced { ms: Some(ms), hits }
    };
    LbvhTimes {
        build,
        tree: bvh.read_tree(gpu).expect("LBVH tree"),
        primary: trace(&uploads[0], false),
        shadow: trace(&uploads[1], true),
        reflection: trace(&uploads[2], false),
    }
}

/// Means per ray of CPU walks of the frame's GPU-built structures over a sample of `rays`
/// (every k-th, at most `config.count_rays`), and how many sampled rays found another
/// triangle (or flag) than the GPU tracers did.
fn walk_counts(
    walker: &Walker<'_>,
    rays: &[Ray],
    gpu: [&Traced; 2],
    any_hit: bool,
    cull: CullMode,
    config: &Config,
) -> WalkCounts {
    if rays.is_empty() || config.count_rays == 0 {
        return WalkCounts::default();
    }
    let stride = rays.len().div_ceil(config.count_rays).max(1);
    let mut sums = [0u64; 4];
    let mut counts = WalkCounts::default();
    let unlike = |walk: &Walk, traced: &Traced, index: usize| {
        traced.hits.get(index).is_some_and(|h| {
            if any_hit {
                h.is_hit() != walk.hit.is_some()
            } else {
                Some(h.triangle).filter(|&t| t != u32::MAX) != walk.hit
            }
        })
    };
    for index in (0..rays.len()).step_by(stride) {
        let grid = walker.grid(&rays[index], any_hit, cull);
        let bvh = walker.bvh(&rays[index], any_hit, cull);
        counts.sampled += 1;
        counts.grid_unlike_gpu += usize::from(unlike(&grid, gpu[0], index));
        counts.bvh_unlike_gpu += usize::from(unlike(&bvh, gpu[1], index));
        for (sum, v) in sums
            .iter_mut()
            .zip([grid.visited, grid.tested, bvh.visited, bvh.tested])
        {
            *sum += u64::from(v);
        }
    }
    let mean = |s: u64| s as f64 / counts.sampled as f64;
    WalkCounts {
        grid_cells: mean(sums[0]),
        grid_tests: mean(sums[1]),
        bvh_nodes: mean(sums[2]),
        bvh_tests: mean(sums[3]),
        ..counts
    }
}

/// Rays whose hit triangle (or any-hit flag) differs between two tracers.
fn disagreements(a: &[RayHit], b: &[RayHit], any_hit: bool) -> Option<usize> {
    if a.is_empty() || a.len() != b.len() {
        return None;
    }
    Some(
        a.iter()
            .zip(b)
            .filter(|(x, y)| {
                if any_hit {
                    x.is_hit() != y.is_hit()
                } else {
                    x.triangle != y.triangle
                }
            })
            .count(),
    )
}

fn count(value: Option<usize>) -> String {
    value.map_or("-".into(), |v| v.to_string())
}

/// Table 1: perspective grids against the uniform grid, per stage, same frames.
fn table1(measured: &[Measured], stamp: &str, report: &mut String) {
    let mut times = Table::new(&[
        "scene",
        "triangles",
        "camera grid build ms",
        "primary trace ms",
        "(light grid fit ms)",
        "light grid build ms",
        "shadow reorder ms",
        "shadow trace ms",
        "grids ms",
        "uniform grid build ms",
        "IVW primary ms",
        "IVW shadow ms",
        "uniform ms",
        "primary speedup",
        "shadow speedup",
        "speedup",
    ]);
    for m in measured {
        let (g, u) = (&m.grids, &m.uniform);
        let uniform_primary = u.build + u.primary.ms.unwrap_or(0.0);
        let uniform_shadow = u.shadow.ms.unwrap_or(0.0);
        times.row(vec![
            m.name.clone(),
            m.triangles.to_string(),
            ms(Some(g.camera_build)),
            ms(Some(g.primary_trace)),
            ms(Some(g.light_fit)),
            ms(Some(g.light_build)),
            ms(Some(g.shadow_reorder)),
            ms(Some(g.shadow_trace)),
            ms(Some(g.primary() + g.shadow())),
            ms(Some(u.build)),
            ms(u.primary.ms),
            ms(u.shadow.ms),
            ms(Some(uniform_primary + uniform_shadow)),
            ratio(uniform_primary, g.primary()),
            ratio(uniform_shadow, g.shadow()),
            ratio(uniform_primary + uniform_shadow, g.primary() + g.shadow()),
        ]);
    }
    let mut counters = Table::new(&[
        "scene",
        "primary rays",
        "shadow rays",
        "camera-grid pairs",
        "camera-grid tests/ray",
        "light-grid pairs",
        "chunks",
        "uniform dims",
        "uniform pairs",
        "IVW cells/primary ray",
        "IVW tests/primary ray",
        "IVW cells/shadow ray",
        "IVW tests/shadow ray",
        "primary hits unlike the frame's",
        "shadow flags unlike the frame's",
        "walked rays unlike IVW / LBVH",
    ]);
    for m in measured {
        let rays = m.rays.primary.len();
        let frame_hits: Vec<RayHit> = m
            .rays
            .frame_prims
            .iter()
            .map(|&triangle| RayHit {
                triangle,
                ..RayHit::MISS
            })
            .collect();
        let frame_shadow: Vec<RayHit> = m
            .rays
            .shadow_occluded_in_frame
            .iter()
            .map(|&o| RayHit {
                triangle: if o { 0 } else { u32::MAX },
                t: if o { 0.0 } else { f32::INFINITY },
                ..RayHit::MISS
            })
            .collect();
        let lights = &m.stats.lights;
        counters.row(vec![
            m.name.clone(),
            rays.to_string(),
            m.rays.shadow.len().to_string(),
            m.stats.pairs.to_string(),
            format!("{:.1}", m.stats.triangles_tested as f64 / rays as f64),
            lights
                .iter()
                .map(|l| l.light_grid_pairs as u64)
                .sum::<u64>()
                .to_string(),
            lights
                .iter()
                .map(|l| l.chunks as u64)
                .sum::<u64>()
                .to_string(),
            format!("{:?}", m.uniform.dims),
            m.uniform.pairs.to_string(),
            format!("{:.1}", m.primary_counts.grid_cells),
            format!("{:.1}", m.primary_counts.grid_tests),
            format!("{:.1}", m.shadow_counts.grid_cells),
            format!("{:.1}", m.shadow_counts.grid_tests),
            count(disagreements(&frame_hits, &m.uniform.primary.hits, false)),
            count(disagreements(&frame_shadow, &m.uniform.shadow.hits, true)),
            {
                let kinds = [&m.primary_counts, &m.shadow_counts, &m.reflection_counts];
                let sum = |f: fn(&WalkCounts) -> usize| kinds.iter().map(|c| f(c)).sum::<usize>();
                format!(
                    "{} / {} of {}",
                    sum(|c| c.grid_unlike_gpu),
                    sum(|c| c.bvh_unlike_gpu),
                    sum(|c| c.sampled)
                )
            },
        ]);
    }
    section(
        report,
        "Table 1: perspective grids against the uniform grid",
        stamp,
        "Grids: the renderer's passes, summed over the scene's lights; the light grid fit \
         (shadow rays from the hits, their compaction, the fitted window) is shown but left out \
         of the sums, as the other tracers are handed the same rays made on the CPU. Uniform: one uniform-grid build (lambda = 2) and IVW closest hit of the frame's \
         primary rays and any hit of its shadow rays. Speedup = uniform / grids (above 1: the \
         perspective grids are faster). Primary: uniform build + IVW primary against camera \
         grid build + primary trace; shadow: IVW shadow against light grid build + reorder + \
         trace. \
         Counters: camera-grid tests per ray from the heat AOV; IVW cells and tests per ray \
         from CPU walks of the GPU-built uniform grid over a sample of the same rays (the \
         last column: sampled rays whose walk found another triangle than IVW or the LBVH on \
         the GPU, i.e. how far the walks can be trusted); \"unlike the frame's\": rays where \
         IVW and the renderer disagree.",
        &[&times, &counters],
    );
}

/// Fig. 10: per pass, the grids (builds included) against the LBVH (its one build counted).
fn fig10(measured: &[Measured], config: &Config, stamp: &str, report: &mut String) {
    let mut table = Table::new(&[
        "scene",
        "grids primary ms",
        "grids shadow ms",
        "grids reflection (IVW) ms",
        "grids reflection (EC) ms",
        "grids frame ms",
        "LBVH build ms",
        "LBVH primary ms",
        "LBVH shadow ms",
        "LBVH reflection ms",
        "LBVH frame ms",
        "LBVH / grids",
        "reflection rays",
        "IVW / LBVH / EC cells, nodes per reflection ray",
        "IVW / LBVH tests per reflection ray",
        "LBVH nodes/primary ray",
        "reflection hits IVW unlike LBVH",
    ]);
    let mut bars = Vec::new();
    for m in measured {
        let (g, u, l) = (&m.grids, &m.uniform, &m.lbvh);
        let reflection = u.build + u.reflection.ms.unwrap_or(0.0);
        let grids = g.primary() + g.shadow() + reflection;
        let lbvh_traces = [&l.primary, &l.shadow, &l.reflection].map(|t| t.ms.unwrap_or(0.0));
        let lbvh = l.build + lbvh_traces.iter().sum::<f64>();
        let rays = m.rays.reflection.len();
        let c = &m.reflection_counts;
        table.row(vec![
            m.name.clone(),
            ms(Some(g.primary())),
            ms(Some(g.shadow())),
            ms(Some(reflection)),
            ms(u.reflection_ec.ms.map(|t| t + u.build)),
            ms(Some(grids)),
            ms(Some(l.build)),
            ms(l.primary.ms),
            ms(l.shadow.ms),
            ms(l.reflection.ms),
            ms(Some(lbvh)),
            ratio(lbvh, grids),
            rays.to_string(),
            format!(
                "{:.1} / {:.1} / {}",
                c.grid_cells,
                c.bvh_nodes,
                if u.reflection_ec.ms.is_some() {
                    format!("{:.1}", u.ec_pairs as f64 / rays.max(1) as f64)
                } else {
                    "-".into()
                }
            ),
            format!("{:.1} / {:.1}", c.grid_tests, c.bvh_tests),
            format!("{:.1}", m.primary_counts.bvh_nodes),
            count(disagreements(&u.reflection.hits, &l.reflection.hits, false)),
        ]);
        bars.push((
            m.name.clone(),
            [
                g.camera_build + g.light_build + u.build,
                g.primary_trace,
                g.shadow_reorder + g.shadow_trace,
                u.reflection.ms.unwrap_or(0.0),
            ],
            [l.build, lbvh_traces[0], lbvh_traces[1], lbvh_traces[2]],
        ));
    }
    section(
        report,
        "Fig. 10: grids against the LBVH per pass, rebuilds included",
        stamp,
        "Grids: primary = camera grid build + trace, shadow = light grid build + reorder + \
         trace (the fit left out, as in Table 1), \
         reflection = uniform grid build + IVW (or EC) of mirror rays from every primary hit. \
         LBVH: one build per frame, then closest hit of the primary and reflection rays and any \
         hit of the shadow rays. Frame columns sum the passes (grids with IVW). Counters: CPU \
         walks of the GPU-built grid and tree over a sample of the rays (EC: (cell, ray) pairs \
         per ray, every cell to the grid's exit).",
        &[&table],
    );
    let path = config.out.join("fig10_passes.svg");
    report_plot(report, &path, plot_fig10(&path, &bars, stamp));
}

/// A named build time of a measured scene.
type BuildSeries = (&'static str, fn(&Measured) -> f64);

/// Fig. 11: build times over the dragons, with log-log slopes.
fn fig11(measured: &[Measured], config: &Config, stamp: &str, report: &mut String) {
    let dragons: Vec<&Measured> = measured.iter().filter(|m| m.dragon).collect();
    if dragons.is_empty() {
        let note = format!(
            "### Fig. 11: skipped, no dragon_*.obj in {}.\n\n",
            scenes_root().join("dragon").display()
        );
        print!("{note}");
        report.push_str(&note);
        return;
    }
    let mut table = Table::new(&[
        "scene",
        "triangles",
        "camera grid build ms",
        "light grid build ms",
        "uniform grid build ms",
        "grid builds ms",
        "LBVH build ms",
        "LBVH / grid builds",
    ]);
    let series: [BuildSeries; 5] = [
        ("camera grid", |m| m.grids.camera_build),
        ("light grid", |m| m.grids.light_build),
        ("uniform grid", |m| m.uniform.build),
        ("grid builds", |m| {
            m.grids.camera_build + m.grids.light_build + m.uniform.build
        }),
        ("LBVH", |m| m.lbvh.build),
    ];
    for m in &dragons {
        let builds = series[3].1(m);
        table.row(vec![
            m.name.clone(),
            m.triangles.to_string(),
            ms(Some(m.grids.camera_build)),
            ms(Some(m.grids.light_build)),
            ms(Some(m.uniform.build)),
            ms(Some(builds)),
            ms(Some(m.lbvh.build)),
            ratio(m.lbvh.build, builds),
        ]);
    }
    let lines: Vec<(String, Vec<(f64, f64)>)> = series
        .iter()
        .map(|(name, f)| {
            (
                name.to_string(),
                dragons.iter().map(|m| (m.triangles as f64, f(m))).collect(),
            )
        })
        .collect();
    let mut slopes = String::from("Log-log slopes of build time against triangles:");
    for (name, points) in &lines {
        let slope = log_log_slope(points).map_or("-".into(), |s| format!("{s:.2}"));
        write!(slopes, " {name} {slope},").unwrap();
    }
    slopes.pop();
    slopes.push('.');
    section(
        report,
        "Fig. 11: build times over the dragons",
        stamp,
        "Camera grid build and light grid build (its fit left out) from the renderer's passes, uniform \
         grid and LBVH builds timed on the same triangles.",
        &[&table],
    );
    report.push_str(&slopes);
    report.push_str("\n\n");
    println!("{slopes}\n");
    if dragons.len() >= 2 {
        let path = config.out.join("fig11_builds.svg");
        report_plot(
            report,
            &path,
            plot_lines(&path, "Fig. 11: builds", "triangles", &lines, stamp),
        );
    }
}

/// Fig. 9: one point light moving away from the model along the line to its centroid.
fn fig9(gpu: &Gpu, config: &Config, entries: &[Entry], stamp: &str, report: &mut String) {
    let owned;
    let model = match entries.iter().find(|e| e.key == "bunny") {
        Some(entry) => entry,
        None => {
            owned = Entry {
                key: "builtin".into(),
                name: "built-in (dynamic)".into(),
                scene: Scene::builtin(),
                time: 0.0,
                dragon: false,
            };
            &owned
        }
    };
    let scene = &model.scene;
    let corners = scene.world_triangles(model.time);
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
    let camera = scene.frame_inputs(model.time).camera;
    // Above and beside the camera, so the model casts shadows the camera sees.
    let away = ((camera.eye - centroid).normalize() + Vec3::Y + Vec3::X * 0.5).normalize();
    let size = config.fig9_size;
    let mut table = Table::new(&[
        "distance / radius",
        "r",
        "light grid fit + build ms",
        "shadow reorder ms",
        "shadow trace ms",
        "shadow ms",
        "rays",
        "chunks",
        "light-grid pairs",
        "non-empty light cells",
    ]);
    let mut lines = Vec::new();
    for r in [64, 128, 256] {
        let options = RenderOptions {
            width: size,
            height: size,
            shadows: ShadowOptions {
                chunk_rays: r,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut renderer = Renderer::new(gpu, options).expect("renderer");
        renderer.set_readback(Readback::NONE);
        let mut line = Vec::new();
        for &distance in &config.distances {
            let mut lit = scene.clone();
            // It replaces an OBJ file's generated headlight; a scene with lights keeps
            // them, and only this light's passes are counted.
            lit.add_point_light(centroid + away * (distance * radius), None);
            let suffix = format!(" {}", lit.light_count() - 1);
            renderer.render(&lit, model.time).expect("frame");
            let samples: Vec<FrameStats> = (0..config.samples)
                .map(|_| renderer.render(&lit, model.time).expect("frame").stats)
                .collect();
            let light_pass = |stats: &FrameStats, prefix: &str| -> f64 {
                let passes = stats.pass_ms.iter();
                passes
                    .filter(|(n, _)| n.starts_with(prefix) && n.ends_with(&suffix))
                    .map(|(_, ms)| ms)
                    .sum()
            };
            let column =
                |prefix: &str| median(samples.iter().map(|s| light_pass(s, prefix)).collect());
            let (grid, reorder, trace) = (
                column("light grid"),
                column("shadow reorder"),
                column("shadow trace"),
            );
            let light = samples[0].lights.last().copied().unwrap_or_default();
            table.row(vec![
                format!("{distance}"),
                r.to_string(),
                ms(Some(grid)),
                ms(Some(reorder)),
                ms(Some(trace)),
                ms(Some(grid + reorder + trace)),
                light.shadow_rays.to_string(),
                light.chunks.to_string(),
                light.light_grid_pairs.to_string(),
                light.non_empty_light_cells.to_string(),
            ]);
            line.push((f64::from(distance), reorder + trace));
        }
        lines.push((format!("r = {r}"), line));
    }
    section(
        report,
        &format!(
            "Fig. 9: shadow time against light distance ({}, {size}x{size})",
            model.name
        ),
        stamp,
        "One point light on the line from the model's centroid, above and beside the camera, at \
         the given multiple of the model's bounding radius. The plot shows reorder + trace (the \
         light grid build is the same work for every r).",
        &[&table],
    );
    let path = config.out.join("fig9_light_distance.svg");
    report_plot(
        report,
        &path,
        plot_lines(
            &path,
            "Fig. 9: shadow reorder + trace",
            "light distance / radius",
            &lines,
            stamp,
        ),
    );
}

/// Fig. 2: triangles tested per primary ray, one PNG per scene.
fn fig2(measured: &[Measured], config: &Config, stamp: &str, report: &mut String) {
    let mut table = Table::new(&["scene", "mean tests/ray", "max tests/ray", "image"]);
    for m in measured {
        if m.heat.is_empty() {
            continue;
        }
        let max = m.heat.iter().copied().max().unwrap_or(0).max(1);
        let mean = m.heat.iter().map(|&h| f64::from(h)).sum::<f64>() / m.heat.len() as f64;
        let file = format!("fig2_heat_{}.png", slug(&m.name));
        let path = config.out.join(&file);
        let side = config.size;
        let image = image::RgbImage::from_fn(side, side, |x, y| {
            let h = m.heat[(y * side + x) as usize];
            // Log scale: a few crowded cells would leave the rest of a linear map black.
            image::Rgb(heat_colour(f64::from(h).ln_1p() / f64::from(max).ln_1p()))
        });
        let written = match image.save(&path) {
            Ok(()) => file,
            Err(e) => format!("not written: {e}"),
        };
        table.row(vec![
            m.name.clone(),
            format!("{mean:.1}"),
            max.to_string(),
            written,
        ]);
    }
    section(
        report,
        "Fig. 2: triangles tested per primary ray",
        stamp,
        "Heat maps of the camera grid's tests per pixel (`Aovs::heat`), black (none) through \
         blue, red and yellow to white (the scene's maximum), on a log scale (ln(1 + tests)).",
        &[&table],
    );
}

fn slug(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect::<String>()
        .split('_')
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("_")
}

/// Black, blue, red, yellow, white over 0..=1.
fn heat_colour(x: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [0.1, 0.2, 0.9],
        [0.9, 0.1, 0.1],
        [1.0, 0.9, 0.1],
        [1.0, 1.0, 1.0],
    ];
    let x = x.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    std::array::from_fn(|k| ((a[k] + (b[k] - a[k]) * f) * 255.0).round() as u8)
}

fn section(report: &mut String, title: &str, stamp: &str, about: &str, tables: &[&Table]) {
    let mut text = format!("### {title}\n\n{stamp}\n\n{about}\n\n");
    for table in tables {
        text.push_str(&table.to_markdown());
        text.push('\n');
    }
    print!("{text}");
    report.push_str(&text);
}

/// Notes the plot in the report, by its name in the output folder (beside `reproduce.md`).
fn report_plot(report: &mut String, path: &Path, result: PlotResult) {
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().to_string());
    let line = match result {
        Ok(()) => format!("Plot: [{name}]({name})\n\n"),
        Err(e) => format!("Plot {name} not written: {e}\n\n"),
    };
    print!("{line}");
    report.push_str(&line);
}

const SERIES_COLOURS: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(214, 39, 40),
];

/// A log-log line plot of named series (every value positive).
fn plot_lines(
    path: &Path,
    title: &str,
    x_label: &str,
    lines: &[(String, Vec<(f64, f64)>)],
    stamp: &str,
) -> PlotResult {
    let points = lines.iter().flat_map(|(_, p)| p.iter().copied());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x0 < x1 && y0 > 0.0 && y1.is_finite()) {
        return Err("fewer than two distinct points with positive times".into());
    }
    let mut x_ticks: Vec<f64> = lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .collect();
    x_ticks.sort_by(f64::total_cmp);
    x_ticks.dedup();
    let (y0, y1) = if y0 < y1 {
        (y0 / 1.5, y1 * 1.5)
    } else {
        (y0 / 2.0, y1 * 2.0)
    };
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(520);
    bottom.draw_text(
        stamp,
        &("sans-serif", 13).into_text_style(&bottom),
        (10, 12),
    )?;
    let mut chart = ChartBuilder::on(&top)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (x0 / 1.2..x1 * 1.2).log_scale().with_key_points(x_ticks),
            (y0..y1).log_scale().with_key_points(nice_ticks(y0, y1)),
        )?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("ms")
        .x_label_formatter(&|x| short_number(*x))
        .y_label_formatter(&|y| short_number(*y))
        .draw()?;
    for (k, (name, points)) in lines.iter().enumerate() {
        let colour = SERIES_COLOURS[k % SERIES_COLOURS.len()];
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(name.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// 1, 2 and 5 times the powers of ten within `lo..=hi` (a log axis's labels).
fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mut ticks = Vec::new();
    let mut decade = 10f64.powf(lo.log10().floor());
    while decade <= hi {
        for m in [1.0, 2.0, 5.0] {
            let t = m * decade;
            if (lo..=hi).contains(&t) {
                ticks.push(t);
            }
        }
        decade *= 10.0;
    }
    ticks
}

/// An axis label: thousands as `k`, whole numbers without decimals.
fn short_number(x: f64) -> String {
    if x >= 1000.0 {
        format!("{:.0}k", x / 1000.0)
    } else if x.fract() == 0.0 {
        format!("{x:.0}")
    } else {
        format!("{x:.1}")
    }
}

/// Fig. 10's plot: per scene, a stacked bar for the grids and one for the LBVH, segments
/// builds, primary, shadow and reflection.
fn plot_fig10(path: &Path, bars: &[(String, [f64; 4], [f64; 4])], stamp: &str) -> PlotResult {
    if bars.is_empty() {
        return Err("no scenes".into());
    }
    let top_ms = bars
        .iter()
        .map(|(_, g, l)| g.iter().sum::<f64>().max(l.iter().sum()))
        .fold(0.0, f64::max)
        * 1.15;
    let root = SVGBackend::new(path, (220 + 140 * bars.len() as u32, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(520);
    bottom.draw_text(
        stamp,
        &("sans-serif", 13).into_text_style(&bottom),
        (10, 12),
    )?;
    let names: Vec<String> = bars.iter().map(|(n, _, _)| n.clone()).collect();
    let mut chart = ChartBuilder::on(&top)
        .caption(
            "Fig. 10: grids (left bar) and LBVH (right bar) per pass",
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5f64..bars.len() as f64 - 0.5, 0.0..top_ms.max(1e-3))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(bars.len())
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                names.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("ms per frame")
        .draw()?;
    let parts = [
        "builds",
        "primary trace",
        "shadow (reorder +) trace",
        "reflection trace",
    ];
    for (k, part) in parts.iter().enumerate() {
        let colour = SERIES_COLOURS[k];
        let mut rects = Vec::new();
        for (i, (_, grids, lbvh)) in bars.iter().enumerate() {
            for (offset, stack) in [(-0.35, grids), (0.02, lbvh)] {
                let below: f64 = stack[..k].iter().sum();
                let x = i as f64 + offset;
                rects.push(Rectangle::new(
                    [(x, below), (x + 0.33, below + stack[k])],
                    colour.filled(),
                ));
            }
        }
        chart
            .draw_series(rects)?
            .label(*part)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn main() {
    let config = Config::from_env();
    let gpu = Gpu::new().expect("a GPU adapter (Vulkan or GL)");
    std::fs::create_dir_all(&config.out)
        .unwrap_or_else(|e| panic!("cannot create {}: {e}", config.out.display()));
    let timing = if PassTimer::new(&gpu, 1).is_gpu_timed() {
        "GPU timestamps"
    } else {
        "wall clock around submit-and-wait"
    };
    let info = &gpu.adapter_info;
    let stamp = format!(
        "{}, {} ({:?}, driver {} {}), {timing}, {size}x{size}, median of {} after a warm-up",
        today(),
        info.name,
        info.backend,
        info.driver,
        info.driver_info,
        config.samples,
        size = config.size,
    );
    println!("{stamp}");
    let entries = scenes(&config);
    let measured: Vec<Measured> = entries
        .iter()
        .map(|entry| measure_scene(&gpu, &config, entry))
        .collect();
    let mut report = format!("## Reproduction\n\n{stamp}\n\n");
    let save = |report: &str| {
        let path = config.out.join("reproduce.md");
        if let Err(e) = std::fs::write(&path, report) {
            eprintln!("cannot write {}: {e}", path.display());
        }
    };
    table1(&measured, &stamp, &mut report);
    fig10(&measured, &config, &stamp, &mut report);
    fig11(&measured, &config, &stamp, &mut report);
    fig2(&measured, &config, &stamp, &mut report);
    save(&report);
    let fig9_stamp = stamp.replace(
        &format!("{0}x{0}", config.size),
        &format!("{0}x{0}", config.fig9_size),
    );
    fig9(&gpu, &config, &entries, &fig9_stamp, &mut report);
    save(&report);
    println!("written to {}", config.out.display());
}
