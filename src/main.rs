//! The `gridrt` command: renders scenes and animations to PNG or EXR, and describes scenes and
//! the GPU.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use glam::Vec3;
use gridrt::render::{RenderOptions, Renderer};
use gridrt::scene::{Camera, Scene};

#[derive(Parser)]
#[command(
    name = "gridrt",
    version,
    about = "Ray traces dynamic triangle scenes on the GPU with per-frame grids"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render frames of a scene (without SCENE: the built-in dynamic scene).
    Render(RenderArgs),
    /// Trace a file of rays through the scene's uniform grid and write their hits.
    Trace(TraceArgs),
    /// Describe a scene (without SCENE: the GPU adapter and its limits).
    Info {
        /// An OBJ, OBJ sequence pattern, glTF/GLB or TOML scene file.
        scene: Option<PathBuf>,
    },
}

#[derive(clap::Args)]
struct RenderArgs {
    /// An OBJ, OBJ sequence pattern (frames/f_%03d.obj), glTF/GLB or TOML scene file.
    scene: Option<PathBuf>,
    /// Frames to render: A..B (half-open) or A..=B (inclusive); default: the whole animation.
    #[arg(long, allow_hyphen_values = true)]
    frames: Option<String>,
    /// Image size WxH.
    #[arg(long, default_value = "256x256", allow_hyphen_values = true, value_parser = parse_size)]
    size: (u32, u32),
    /// Output path; `####` becomes the zero-padded frame number; `.png` writes 8-bit sRGB,
    /// `.exr` linear float.
    #[arg(long, default_value = "out/frame_####.png")]
    out: String,
    /// Also write an EXR per frame with layers depth, prim, normal and heat.
    #[arg(long)]
    aov: bool,
    /// Write per-frame statistics (pass timings and counters) as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Camera position x,y,z (overrides the scene's camera).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_position)]
    eye: Option<Vec3>,
    /// Camera target x,y,z.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_position)]
    target: Option<Vec3>,
    /// Camera up x,y,z (not zero).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_direction)]
    up: Option<Vec3>,
    /// Vertical field of view in degrees, in (0, 180).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_fov)]
    fov: Option<f32>,
    /// Scale of every light's intensity (finite, >= 0).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true, value_parser = parse_scale)]
    light_scale: f32,
    /// Exposure applied before tonemapping (finite, >= 0).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true, value_parser = parse_scale)]
    exposure: f32,
    /// Camera-grid tile size in pixels (1 to 16).
    #[arg(long, default_value_t = gridrt::camera_grid::gpu::DEFAULT_TILE_SIZE, allow_hyphen_values = true,
          value_parser = clap::value_parser!(u32).range(1..=MAX_TILE_SIZE as i64))]
    tile_size: u32,
    /// Camera-grid depth slices (1 to 1024).
    #[arg(long, default_value_t = gridrt::camera_grid::gpu::DEFAULT_SLICE_COUNT, allow_hyphen_values = true,
          value_parser = clap::value_parser!(u32).range(1..=MAX_SLICES as i64))]
    slices: u32,
    /// Tiles per tracing workgroup side (the paper's k; 1 = direct mapping; at most 4, and
    /// tile size x k at most 16).
    #[arg(long, default_value_t = gridrt::camera_grid::gpu::DEFAULT_TILES_PER_GROUP, allow_hyphen_values = true,
          value_parser = clap::value_parser!(u32)
              .range(1..=gridrt::camera_grid::gpu::MAX_TILES_PER_GROUP as i64))]
    tiles_per_group: u32,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

/// A tracing workgroup holds at most 256 invocations, one per pixel of its tiles: tile size
/// times tiles per group is at most 16.
const MAX_TILE_SIZE: u32 = 16;
/// More depth slices than this only cost memory (cells are tiles x slices).
const MAX_SLICES: u32 = 1024;
/// Camera coordinates beyond this magnitude overflow f32 in the camera's basis.
const MAX_COORDINATE: f32 = 1e15;
/// Frames one run may render: beyond this a typo (`--frames 0..10000000000`) would run for
/// days.
const MAX_FRAMES_PER_RUN: usize = 1_000_000;

fn parse_number(s: &str) -> Result<f32, String> {
    s.trim()
        .parse::<f32>()
        .map_err(|_| format!("expected a number, got {s:?}"))
}

/// Exposure and light scale: finite and not negative.
fn parse_scale(s: &str) -> Result<f32, String> {
    let value = parse_number(s)?;
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(format!("must be a finite number >= 0, got {s}"))
    }
}

fn parse_fov(s: &str) -> Result<f32, String> {
    let value = parse_number(s)?;
    if value > 0.0 && value < 180.0 {
        Ok(value)
    } else {
        Err(format!("must be a number of degrees in (0, 180), got {s}"))
    }
}

fn parse_position(s: &str) -> Result<Vec3, String> {
    let v = parse_vec3(s)?;
    if v.abs().max_element() <= MAX_COORDINATE {
        Ok(v)
    } else {
        Err(format!(
            "coordinates must be at most {MAX_COORDINATE:e} in magnitude, got {s:?}"
        ))
    }
}

fn parse_direction(s: &str) -> Result<Vec3, String> {
    let v = parse_position(s)?;
    if v.length_squared() > 0.0 && v.length_squared().is_finite() {
        Ok(v)
    } else {
        Err(format!("must be a non-zero direction, got {s:?}"))
    }
}

#[derive(clap::Args)]
struct TraceArgs {
    /// An OBJ, OBJ sequence pattern, glTF/GLB or TOML scene file (without: the built-in scene).
    scene: Option<PathBuf>,
    /// Rays: little-endian f32, 8 per ray (origin x y z, t_min, direction x y z, t_max).
    #[arg(long)]
    rays: PathBuf,
    /// Hits: per ray t (f32, +inf on a miss), triangle id (u32, u32::MAX on a miss), u, v
    /// (f32); with --any-hit one u32 per ray (1 if anything lies in t_min < t < t_max).
    #[arg(long)]
    out: PathBuf,
    /// Write one any-hit flag per ray instead of the closest hit.
    #[arg(long)]
    any_hit: bool,
    /// The secondary-ray tracer over the uniform grid.
    #[arg(long, value_enum, default_value = "auto")]
    secondary: SecondaryArg,
    /// Scene time in seconds (the pose traced).
    #[arg(long, default_value_t = 0.0)]
    time: f32,
    /// Uniform grid cells per triangle (lambda).
    #[arg(long, default_value_t = gridrt::uniform_grid::DEFAULT_DENSITY)]
    density: f32,
    /// A fixed N^3 grid instead of the density.
    #[arg(long)]
    resolution: Option<u32>,
    /// Write the grid and tracer statistics as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SecondaryArg {
    Ivw,
    Ec,
    Auto,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH such as 640x360, got {s:?}"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| (1..=16384).contains(&n))
            .ok_or_else(|| format!("size {v:?} must be a whole number from 1 to 16384"))
    };
    Ok((parse(w)?, parse(h)?))
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("expected three numbers x,y,z, got {s:?}"))?;
    match parts[..] {
        [x, y, z] if parts.iter().all(|v| v.is_finite()) => Ok(Vec3::new(x, y, z)),
        _ => Err(format!("expected three finite numbers x,y,z, got {s:?}")),
    }
}

/// Frame numbers from `A..B` or `A..=B`.
fn parse_frames(s: &str, frame_count: usize) -> Result<std::ops::Range<usize>, String> {
    let bad = || format!("--frames expects A..B or A..=B with whole numbers, got {s:?}");
    let (a, b, inclusive) = if let Some((a, b)) = s.split_once("..=") {
        (a, b, true)
    } else if let Some((a, b)) = s.split_once("..") {
        (a, b, false)
    } else {
        return Err(bad());
    };
    let a: usize = a.trim().parse().map_err(|_| bad())?;
    let b: usize = if b.trim().is_empty() {
        frame_count
    } else {
        b.trim()
            .parse::<usize>()
            .ok()
            .and_then(|b| b.checked_add(usize::from(inclusive)))
            .ok_or_else(bad)?
    };
    if a >= b {
        return Err(format!("--frames {s:?} selects no frame"));
    }
    if b - a > MAX_FRAMES_PER_RUN {
        return Err(format!(
            "--frames {s:?} selects {} frames; at most {MAX_FRAMES_PER_RUN} per run",
            b - a
        ));
    }
    if b > frame_count {
        eprintln!(
            "warning: --frames {s:?} goes past the animation's {frame_count} frames; \
             the last pose holds"
        );
    }
    Ok(a..b)
}

/// `pattern` with its run of `#` replaced by the zero-padded frame number.
fn frame_path(pattern: &str, frame: usize) -> PathBuf {
    match pattern.find('#') {
        Some(start) => {
            let width = pattern[start..].chars().take_while(|&c| c == '#').count();
            let number = format!("{frame:0width$}");
            PathBuf::from(format!(
                "{}{number}{}",
                &pattern[..start],
                &pattern[start + width..]
            ))
        }
        None => PathBuf::from(pattern),
    }
}

fn load_scene(path: Option<&Path>) -> Result<Scene, String> {
    match path {
        None => Ok(Scene::builtin()),
        Some(path) => Scene::load(path).map_err(|e| e.to_string()),
    }
}

fn render(args: RenderArgs) -> Result<(), String> {
    let scene = load_scene(args.scene.as_deref())?;
    for warning in &scene.warnings {
        eprintln!("warning: {warning}");
    }
    let frames = match &args.frames {
        Some(spec) => parse_frames(spec, scene.frame_count())?,
        None => 0..scene.frame_count().max(1),
    };
    let extension = Path::new(&args.out)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let exr = match extension.as_deref() {
        Some("png") => false,
        Some("exr") => true,
        _ => return Err(format!("--out {:?} must end in .png or .exr", args.out)),
    };
    if frames.len() > 1 && !args.out.contains('#') {
        return Err(format!(
            "--out {:?} has no #### for the frame number, so {} frames would overwrite one file",
            args.out,
            frames.len()
        ));
    }
    if args.tile_size * args.tiles_per_group > MAX_TILE_SIZE {
        return Err(format!(
            "--tile-size {} x --tiles-per-group {} must be at most {MAX_TILE_SIZE} \
             (a tracing workgroup holds at most 256 pixels)",
            args.tile_size, args.tiles_per_group
        ));
    }
    let (width, height) = args.size;
    let mut options = RenderOptions {
        width,
        height,
        tiles_per_group: args.tiles_per_group,
        ..Default::default()
    };
    options.grid.tile_size = args.tile_size;
    options.grid.slice_count = args.slices;
    options.shading.exposure = args.exposure;
    options.shading.light_scale = args.light_scale;
    let gpu = gridrt::Gpu::new().map_err(|e| e.to_string())?;
    let mut renderer = Renderer::new(&gpu, options).map_err(|e| e.to_string())?;
    let progress = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(frames.len() as u64)
    };
    progress.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} frames  {per_sec}  eta {eta}  {msg}",
        )
        .expect("valid template"),
    );
    let mut all_stats = Vec::new();
    for frame_number in frames {
        let time = scene.frame_time(frame_number);
        renderer.set_camera(camera_override(&scene, &args, time));
        let mut frame = renderer
            .render(&scene, time)
            .map_err(|e| format!("frame {frame_number}: {e}"))?;
        frame.stats.time = time;
        let path = frame_path(&args.out, frame_number);
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        if exr {
            gridrt::export::write_exr(&path, &frame)
        } else {
            gridrt::export::write_png(&path, &frame)
        }
        .map_err(|e| e.to_string())?;
        if args.aov {
            let aov_path = path.with_file_name(format!(
                "{}_aov.exr",
                path.file_stem().and_then(|s| s.to_str()).unwrap_or("frame")
            ));
            gridrt::export::write_aov_exr(&aov_path, &frame).map_err(|e| e.to_string())?;
        }
        progress.set_message(path.display().to_string());
        progress.inc(1);
        all_stats.push(frame.stats);
    }
    progress.finish();
    if let Some(stats_path) = &args.stats {
        let json = serde_json::to_string_pretty(&all_stats).expect("stats serialize");
        std::fs::write(stats_path, json)
            .map_err(|e| format!("cannot write {}: {e}", stats_path.display()))?;
    }
    Ok(())
}

/// The scene's camera at `time` with the fields given on the command line replaced, or
/// `None` when none is given.
fn camera_override(scene: &Scene, args: &RenderArgs, time: f32) -> Option<Camera> {
    if args.eye.is_none() && args.target.is_none() && args.up.is_none() && args.fov.is_none() {
        return None;
    }
    let base = scene.frame_inputs(time).camera;
    Some(Camera {
        eye: args.eye.unwrap_or(base.eye),
        target: args.target.unwrap_or(base.target),
        up: args.up.unwrap_or(base.up),
        fov_y_degrees: args.fov.unwrap_or(base.fov_y_degrees),
        ..base
    })
}

/// The rays of a RAYS file, or an error naming the file and the first bad ray.
fn read_rays(path: &Path) -> Result<Vec<gridrt::uniform_grid::Ray>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if bytes.len() % 32 != 0 {
        return Err(format!(
            "{}: {} bytes is not a whole number of 32-byte rays (ray {} is cut short)",
            path.display(),
            bytes.len(),
            bytes.len() / 32
        ));
    }
    let rays: Vec<gridrt::uniform_grid::Ray> = bytes
        .chunks_exact(32)
        .map(|chunk| {
            let mut words = [0f32; 8];
            for (w, b) in words.iter_mut().zip(chunk.chunks_exact(4)) {
                *w = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
            gridrt::uniform_grid::Ray {
                origin: [words[0], words[1], words[2]],
                t_min: words[3],
                direction: [words[4], words[5], words[6]],
                t_max: words[7],
            }
        })
        .collect();
    gridrt::trace::check_rays(&rays).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(rays)
}

fn trace(args: TraceArgs) -> Result<(), String> {
    use gridrt::trace::{Secondary, Tracer, TracerOptions};
    use gridrt::uniform_grid::Resolution;
    let scene = load_scene(args.scene.as_deref())?;
    for warning in &scene.warnings {
        eprintln!("warning: {warning}");
    }
    if !args.time.is_finite() {
        return Err(format!("--time must be finite, got {}", args.time));
    }
    let rays = read_rays(&args.rays)?;
    let options = TracerOptions {
        resolution: match args.resolution {
            Some(n) => Resolution::Fixed(n),
            None => Resolution::Density(args.density),
        },
        secondary: match args.secondary {
            SecondaryArg::Ivw => Secondary::Ivw,
            SecondaryArg::Ec => Secondary::Ec,
            SecondaryArg::Auto => Secondary::Auto,
        },
        ..Default::default()
    };
    let gpu = gridrt::Gpu::new().map_err(|e| e.to_string())?;
    let mut tracer = Tracer::new(&gpu, options).map_err(|e| e.to_string())?;
    let start = std::time::Instant::now();
    tracer
        .load_scene(&scene, args.time)
        .map_err(|e| e.to_string())?;
    let build_ms = start.elapsed().as_secs_f64() * 1e3;
    let start = std::time::Instant::now();
    let mut out = Vec::with_capacity(rays.len() * if args.any_hit { 4 } else { 16 });
    if args.any_hit {
        for hit in tracer.any_hits(&rays).map_err(|e| e.to_string())? {
            out.extend_from_slice(&u32::from(hit).to_le_bytes());
        }
    } else {
        for hit in tracer.closest_hits(&rays).map_err(|e| e.to_string())? {
            out.extend_from_slice(&hit.t.to_le_bytes());
            out.extend_from_slice(&hit.triangle.to_le_bytes());
            out.extend_from_slice(&hit.u.to_le_bytes());
            out.extend_from_slice(&hit.v.to_le_bytes());
        }
    }
    let trace_ms = start.elapsed().as_secs_f64() * 1e3;
    std::fs::write(&args.out, out)
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;
    if let Some(stats_path) = &args.stats {
        let grid = tracer.grid_stats().map_err(|e| e.to_string())?;
        let json = serde_json::json!({
            "adapter": gpu.describe(),
            "secondary": format!("{:?}", tracer.secondary()).to_lowercase(),
            "rays": rays.len(),
            "triangles": scene.triangle_count(),
            "grid_dims": grid.info.dims,
            "grid_candidates": grid.candidates,
            "grid_pairs": grid.pairs,
            "build_ms": build_ms,
            "trace_ms": trace_ms,
        });
        std::fs::write(
            stats_path,
            serde_json::to_string_pretty(&json).expect("json"),
        )
        .map_err(|e| format!("cannot write {}: {e}", stats_path.display()))?;
    }
    Ok(())
}

fn info(scene: Option<PathBuf>) -> Result<(), String> {
    if let Some(path) = scene {
        let scene = Scene::load(&path).map_err(|e| e.to_string())?;
        println!("{}", scene.info());
        for warning in &scene.warnings {
            println!("warning: {warning}");
        }
        return Ok(());
    }
    let gpu = gridrt::Gpu::new().map_err(|e| e.to_string())?;
    let l = &gpu.limits;
    println!("adapter: {}", gpu.describe());
    println!(
        "timestamp queries: {}",
        if gpu.supports_timestamps() {
            "yes"
        } else {
            "no"
        }
    );
    println!(
        "max storage buffer binding: {} MiB",
        l.max_storage_buffer_binding_size >> 20
    );
    println!("max buffer size: {} MiB", l.max_buffer_size >> 20);
    println!(
        "max storage buffers per stage: {}",
        l.max_storage_buffers_per_shader_stage
    );
    println!(
        "max workgroup storage: {} KiB",
        l.max_compute_workgroup_storage_size >> 10
    );
    println!(
        "max invocations per workgroup: {}",
        l.max_compute_invocations_per_workgroup
    );
    println!(
        "max workgroups per dimension: {}",
        l.max_compute_workgroups_per_dimension
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (name, result) = match cli.command {
        Command::Render(args) => ("render", render(args)),
        Command::Trace(args) => ("trace", trace(args)),
        Command::Info { scene } => ("info", info(scene)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("gridrt {name}: {message}");
            ExitCode::FAILURE
        }
    }
}
