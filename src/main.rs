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
    #[arg(long)]
    frames: Option<String>,
    /// Image size WxH.
    #[arg(long, default_value = "256x256", value_parser = parse_size)]
    size: (u32, u32),
    /// Output path; `####` becomes the zero-padded frame number; `.png` writes 8-bit sRGB,
    /// `.exr` linear float.
    #[arg(long, default_value = "out/frame_####.png")]
    out: String,
    /// Also write an EXR per frame with layers depth, prim, normal, heat and shadow.
    #[arg(long)]
    aov: bool,
    /// Write per-frame statistics (pass timings and counters) as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Camera position x,y,z (overrides the scene's camera).
    #[arg(long, value_parser = parse_vec3)]
    eye: Option<Vec3>,
    /// Camera target x,y,z.
    #[arg(long, value_parser = parse_vec3)]
    target: Option<Vec3>,
    /// Camera up x,y,z.
    #[arg(long, value_parser = parse_vec3)]
    up: Option<Vec3>,
    /// Vertical field of view in degrees.
    #[arg(long)]
    fov: Option<f32>,
    /// Add a point light x,y,z[,intensity] (repeatable; intensity in candela, by default
    /// the squared distance to the scene's centre). The headlight a scene without lights
    /// gets is then not added.
    #[arg(long = "point-light", value_parser = parse_point_light, allow_hyphen_values = true)]
    point_lights: Vec<(Vec3, Option<f32>)>,
    /// Scale of every light's intensity.
    #[arg(long, default_value_t = 1.0)]
    light_scale: f32,
    /// Exposure applied before tonemapping.
    #[arg(long, default_value_t = 1.0)]
    exposure: f32,
    /// Camera-grid tile size in pixels.
    #[arg(long, default_value_t = gridrt::camera_grid::gpu::DEFAULT_TILE_SIZE)]
    tile_size: u32,
    /// Camera-grid depth slices.
    #[arg(long, default_value_t = gridrt::camera_grid::gpu::DEFAULT_SLICE_COUNT)]
    slices: u32,
    /// Tiles per tracing workgroup side (the paper's k; 1 = direct mapping).
    #[arg(long, default_value_t = gridrt::camera_grid::gpu::DEFAULT_TILES_PER_GROUP)]
    tiles_per_group: u32,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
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

fn parse_point_light(s: &str) -> Result<(Vec3, Option<f32>), String> {
    let parts: Vec<&str> = s.split(',').collect();
    let bad = || format!("expected x,y,z or x,y,z,intensity with finite numbers, got {s:?}");
    let intensity = match parts.len() {
        3 => None,
        4 => Some(
            parts[3]
                .trim()
                .parse::<f32>()
                .ok()
                .filter(|i| i.is_finite() && *i >= 0.0)
                .ok_or_else(bad)?,
        ),
        _ => return Err(bad()),
    };
    Ok((
        parse_vec3(&parts[..3].join(",")).map_err(|_| bad())?,
        intensity,
    ))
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
    let mut scene = load_scene(args.scene.as_deref())?;
    for &(position, intensity) in &args.point_lights {
        scene.add_point_light(position, intensity);
    }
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
