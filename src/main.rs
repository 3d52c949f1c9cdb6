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
        /// Print one JSON object (for scripts) instead of text.
        #[arg(long)]
        json: bool,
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
    /// Also write an EXR per frame with layers depth, prim, normal, heat and shadow.
    #[arg(long)]
    aov: bool,
    /// Stream per-frame statistics as JSON Lines: one object per frame as it is written, with
    /// the frame number, adapter, options, pass timings and counters.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Render only shard I of N (0 <= I < N): the frames f with f mod N = I, so N machines
    /// running shards 0..N-1 together write exactly the frames of one unsharded run.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<gridrt::export::Shard>,
    /// Go on after a frame fails, list the failures at the end and exit non-zero.
    #[arg(long)]
    keep_going: bool,
    /// Render one frame at a time (no overlap of rendering, readback and file writing).
    #[arg(long)]
    no_pipeline: bool,
    /// Print the frames and files this run would write, and render nothing.
    #[arg(long)]
    dry_run: bool,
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
    /// Add a point light x,y,z[,intensity] (repeatable; intensity in candela, by default
    /// the squared distance to the scene's centre). The headlight a scene without lights
    /// gets is then not added.
    #[arg(long = "point-light", value_parser = parse_point_light, allow_hyphen_values = true)]
    point_lights: Vec<(Vec3, Option<f32>)>,
    /// Scale of every light's intensity (finite, >= 0).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true, value_parser = parse_scale)]
    light_scale: f32,
    /// Exposure applied before tonemapping (finite, >= 0).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true, value_parser = parse_scale)]
    exposure: f32,
    /// Camera-grid tile size in pixels (1 to 16).
    #[arg(long, default_value_t = gridrt::render::DEFAULT_TILE_SIZE, allow_hyphen_values = true,
          value_parser = clap::value_parser!(u32).range(1..=MAX_TILE_SIZE as i64))]
    tile_size: u32,
    /// Camera-grid depth slices (1 to 1024).
    #[arg(long, default_value_t = gridrt::render::DEFAULT_SLICE_COUNT, allow_hyphen_values = true,
          value_parser = clap::value_parser!(u32).range(1..=MAX_SLICES as i64))]
    slices: u32,
    /// Camera-grid slice boundaries: equal depth steps, equal depth ratios, or from each
    /// frame's depth distribution (about equal pairs per slice) [default: the adapter's,
    /// `gridrt info`].
    #[arg(long, value_enum)]
    slice_spacing: Option<SpacingArg>,
    /// Depth from the eye (scene units) where primary rays start; geometry nearer is clipped
    /// (finite, > 0; scenes in small units want a smaller one).
    #[arg(long, default_value_t = gridrt::render::DEFAULT_NEAR_CLIP, allow_hyphen_values = true,
          value_parser = parse_near_clip)]
    near_clip: f32,
    /// Tiles per tracing workgroup side (the paper's k; 1 = direct mapping; at most 4, and
    /// tile size x k at most 16).
    #[arg(long, default_value_t = gridrt::render::DEFAULT_TILES_PER_GROUP, allow_hyphen_values = true,
          value_parser = clap::value_parser!(u32)
              .range(1..=gridrt::render::MAX_TILES_PER_GROUP as i64))]
    tiles_per_group: u32,
    /// What primary and shadow rays are traced through: the perspective grids (camera and
    /// light grids), the per-frame uniform grid (IVW) or the per-frame LBVH.
    #[arg(long, value_enum, default_value = "grids")]
    accel: AccelArg,
    /// Bounces of secondary rays (mirror reflection, refraction) through the per-frame
    /// uniform grid, 0 to 8; 0 traces none.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true,
          value_parser = clap::value_parser!(u32).range(0..=gridrt::render::MAX_BOUNCES as i64))]
    bounces: u32,
    /// The tracer of the secondary rays over the uniform grid (`auto`: chosen per adapter;
    /// `--stats` reports the choice).
    #[arg(long, value_enum, default_value = "auto")]
    secondary: SecondaryArg,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum SpacingArg {
    Uniform,
    Geometric,
    Adaptive,
}

impl From<SpacingArg> for gridrt::render::SliceSpacing {
    fn from(arg: SpacingArg) -> Self {
        match arg {
            SpacingArg::Uniform => Self::Uniform,
            SpacingArg::Geometric => Self::Geometric,
            SpacingArg::Adaptive => Self::Adaptive,
        }
    }
}

/// The slice spacing a render uses: `--slice-spacing`, else the default.
fn slice_spacing(args: &RenderArgs) -> gridrt::render::SliceSpacing {
    args.slice_spacing
        .map_or(gridrt::render::DEFAULT_SLICE_SPACING, Into::into)
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum AccelArg {
    Grids,
    Uniform,
    Bvh,
}

impl From<AccelArg> for gridrt::render::Accel {
    fn from(arg: AccelArg) -> Self {
        match arg {
            AccelArg::Grids => gridrt::render::Accel::Grids,
            AccelArg::Uniform => gridrt::render::Accel::Uniform,
            AccelArg::Bvh => gridrt::render::Accel::Bvh,
        }
    }
}

/// A tracing workgroup holds at most 256 invocations, one per pixel of its tiles: tile size
/// times tiles per group is at most 16.
const MAX_TILE_SIZE: u32 = 16;
/// More depth slices than this only cost memory (cells are tiles x slices).
const MAX_SLICES: u32 = 1024;
/// Camera coordinates beyond this magnitude overflow f32 in the camera's basis.
const MAX_COORDINATE: f32 = gridrt::scene::Camera::MAX_COORDINATE;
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

fn parse_near_clip(s: &str) -> Result<f32, String> {
    let value = parse_number(s)?;
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(format!("must be a finite depth > 0, got {s}"))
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
    #[arg(long, default_value_t = gridrt::trace::DEFAULT_DENSITY)]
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

impl From<SecondaryArg> for gridrt::trace::Secondary {
    fn from(arg: SecondaryArg) -> Self {
        match arg {
            SecondaryArg::Ivw => Self::Ivw,
            SecondaryArg::Ec => Self::Ec,
            SecondaryArg::Auto => Self::Auto,
        }
    }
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

fn parse_shard(s: &str) -> Result<gridrt::export::Shard, String> {
    s.parse()
        .map_err(|e: gridrt::export::ShardError| e.to_string())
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

fn load_scene(path: Option<&Path>) -> Result<Scene, String> {
    match path {
        None => Ok(Scene::builtin()),
        Some(path) => Scene::load(path).map_err(|e| e.to_string()),
    }
}

/// Why `--out` names no PNG or EXR file: a bare `.png` is a hidden file with no extension.
fn out_format_problem(out: &str) -> String {
    let name = Path::new(out)
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("");
    let bare_extension = name
        .strip_prefix('.')
        .is_some_and(|e| e.eq_ignore_ascii_case("png") || e.eq_ignore_ascii_case("exr"));
    if bare_extension {
        format!("--out {out:?} has no file name before {name:?} (for example frame_####{name})")
    } else {
        format!("--out {out:?} must end in .png or .exr")
    }
}

fn render(args: RenderArgs) -> Result<(), String> {
    use gridrt::export::{self, ExportOptions, FrameEvent, FrameRequest, Shard};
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
    if export::ImageFormat::from_path(&args.out).is_none() {
        return Err(out_format_problem(&args.out));
    }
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
    let shard = args.shard.unwrap_or(Shard::ALL);
    let frames: Vec<usize> = shard.select(frames).collect();
    let mut export_options = ExportOptions::new(args.out.clone());
    export_options.aov = args.aov;
    export_options.keep_going = args.keep_going;
    export_options.pipelined = !args.no_pipeline;
    if args.dry_run {
        for &frame in &frames {
            let path = export::frame_path(&args.out, frame);
            println!("frame {frame}: {}", path.display());
        }
        return Ok(());
    }
    let (width, height) = args.size;
    let mut options = RenderOptions {
        width,
        height,
        tiles_per_group: args.tiles_per_group,
        accel: args.accel.into(),
        ..Default::default()
    };
    options.grid.tile_size = args.tile_size;
    options.grid.slice_count = args.slices;
    options.grid.spacing = slice_spacing(&args);
    options.grid.near_clip = args.near_clip;
    options.shading.exposure = args.exposure;
    options.shading.light_scale = args.light_scale;
    options.bounces = args.bounces;
    options.secondary = args.secondary.into();
    let gpu = gridrt::Gpu::new().map_err(|e| e.to_string())?;
    let mut renderer = Renderer::new(&gpu, options).map_err(|e| e.to_string())?;
    let mut stats_file = match &args.stats {
        Some(path) => Some(std::io::BufWriter::new(
            path.parent()
                .filter(|d| !d.as_os_str().is_empty())
                .map_or(Ok(()), std::fs::create_dir_all)
                .and_then(|()| std::fs::File::create(path))
                .map_err(|e| format!("cannot create {}: {e}", path.display()))?,
        )),
        None => None,
    };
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
    let requests = frames.iter().map(|&number| {
        let time = scene.frame_time(number);
        FrameRequest {
            number,
            time,
            camera: camera_override(&scene, &args, time),
        }
    });
    let adapter = gpu.describe();
    let mut stats_error = None;
    let summary = export::export_frames(
        &mut renderer,
        &scene,
        requests,
        &export_options,
        |event| match event {
            FrameEvent::Written {
                frame,
                paths,
                stats,
            } => {
                progress.set_message(paths[0].display().to_string());
                progress.inc(1);
                if let (Some(file), None) = (&mut stats_file, &stats_error) {
                    let line = stats_line(frame, &adapter, &args, shard, stats);
                    if let Err(e) = write_line(file, &line) {
                        stats_error = Some(e);
                    }
                }
            }
            FrameEvent::Failed(failure) => progress.println(format!("error: {failure}")),
        },
    );
    progress.finish();
    if let (Some(e), Some(path)) = (stats_error, &args.stats) {
        return Err(format!("cannot write {}: {e}", path.display()));
    }
    match summary.failures.len() {
        0 => Ok(()),
        1 if !args.keep_going => {
            let failure = &summary.failures[0];
            Err(format!(
                "{failure}; stopped there, {} frames written",
                summary.written
            ))
        }
        _ => {
            let list: Vec<String> = summary.failures.iter().map(|f| f.to_string()).collect();
            Err(format!(
                "{} of {} frames failed ({} written):\n  {}",
                summary.failures.len(),
                frames.len(),
                summary.written,
                list.join("\n  ")
            ))
        }
    }
}

fn write_line(file: &mut impl std::io::Write, line: &serde_json::Value) -> std::io::Result<()> {
    serde_json::to_writer(&mut *file, line)?;
    file.write_all(b"\n")?;
    // Flushed per frame, so the lines of a run that stops are on disk.
    file.flush()
}

/// The `--stats` line of one frame: what shaped it and what it cost.
fn stats_line(
    frame: usize,
    adapter: &str,
    args: &RenderArgs,
    shard: gridrt::export::Shard,
    stats: &gridrt::render::FrameStats,
) -> serde_json::Value {
    let vec3 = |v: Option<Vec3>| v.map(|v| [v.x, v.y, v.z]);
    serde_json::json!({
        "frame": frame,
        "adapter": adapter,
        "options": {
            "scene": args.scene,
            "size": [args.size.0, args.size.1],
            "out": args.out,
            "aov": args.aov,
            "tile_size": args.tile_size,
            "slices": args.slices,
            "slice_spacing": slice_spacing(args).name(),
            "near_clip": args.near_clip,
            "tiles_per_group": args.tiles_per_group,
            "accel": gridrt::render::Accel::from(args.accel),
            "exposure": args.exposure,
            "light_scale": args.light_scale,
            "eye": vec3(args.eye),
            "target": vec3(args.target),
            "up": vec3(args.up),
            "fov": args.fov,
            "shard": [shard.index, shard.count],
            "pipelined": !args.no_pipeline,
            "bounces": args.bounces,
            "secondary": format!("{:?}", gridrt::trace::Secondary::from(args.secondary)).to_lowercase(),
        },
        "stats": stats,
    })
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
fn read_rays(path: &Path) -> Result<Vec<gridrt::trace::Ray>, String> {
    use std::io::Read as _;
    // A pipe or device may never end (`/dev/zero`): read at most this many rays from one.
    const MAX_STREAMED_RAYS: u64 = 1 << 24;
    let cannot_read = |e: std::io::Error| format!("cannot read {}: {e}", path.display());
    let file = std::fs::File::open(path).map_err(cannot_read)?;
    let regular = file.metadata().map_err(cannot_read)?.is_file();
    let mut bytes = Vec::new();
    if regular {
        (&file).read_to_end(&mut bytes).map_err(cannot_read)?;
    } else {
        file.take(MAX_STREAMED_RAYS * 32 + 1)
            .read_to_end(&mut bytes)
            .map_err(cannot_read)?;
        if bytes.len() as u64 > MAX_STREAMED_RAYS * 32 {
            return Err(format!(
                "{}: not a regular file, and it holds more than {MAX_STREAMED_RAYS} rays (write them to a file)",
                path.display()
            ));
        }
    }
    if bytes.len() % 32 != 0 {
        return Err(format!(
            "{}: {} bytes is not a whole number of 32-byte rays (ray {} is cut short)",
            path.display(),
            bytes.len(),
            bytes.len() / 32
        ));
    }
    let rays: Vec<gridrt::trace::Ray> = bytes
        .chunks_exact(32)
        .map(|chunk| {
            let mut words = [0f32; 8];
            for (w, b) in words.iter_mut().zip(chunk.chunks_exact(4)) {
                *w = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
            gridrt::trace::Ray {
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
    use gridrt::trace::{Resolution, Tracer, TracerOptions};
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
        secondary: args.secondary.into(),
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

fn info(scene: Option<PathBuf>, json: bool) -> Result<(), String> {
    if let Some(path) = scene {
        let scene = Scene::load(&path).map_err(|e| e.to_string())?;
        if json {
            let value = serde_json::json!({
                "scene": scene.info(),
                "warnings": scene.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
            });
            println!("{value}");
            return Ok(());
        }
        println!("{}", scene.info());
        for warning in &scene.warnings {
            println!("warning: {warning}");
        }
        return Ok(());
    }
    let gpu = gridrt::Gpu::new().map_err(|e| e.to_string())?;
    let l = &gpu.limits;
    let primitives = gridrt::internals::primitives::PrimitiveConfig::for_gpu(&gpu);
    // What a render on this adapter uses unless told otherwise.
    let grid_defaults = serde_json::json!({
        "tile_size": gridrt::render::DEFAULT_TILE_SIZE,
        "tiles_per_group": gridrt::render::DEFAULT_TILES_PER_GROUP,
        "slices": gridrt::render::DEFAULT_SLICE_COUNT,
        "slice_spacing": gridrt::render::DEFAULT_SLICE_SPACING.name(),
        "near_clip": gridrt::render::DEFAULT_NEAR_CLIP,
        "trace_variant": gridrt::render::TraceVariant::for_adapter(&gpu.adapter_info).name(),
    });
    if json {
        let i = &gpu.adapter_info;
        let value = serde_json::json!({
            "adapter": {
                "name": i.name,
                "backend": format!("{:?}", i.backend),
                "device_type": format!("{:?}", i.device_type),
                "driver": i.driver,
                "driver_info": i.driver_info,
                "vendor": i.vendor,
                "device": i.device,
            },
            "timestamp_queries": gpu.supports_timestamps(),
            "subgroups": gpu.supports_subgroups(),
            "primitives": {
                "scan_kernels": primitives.scan_kernels.name(),
                "chunk_items": primitives.chunk_items,
                "subgroup_items": primitives.subgroup_items,
                "workgroup_size": primitives.workgroup_size,
                "sort_items": primitives.sort_items,
            },
            "camera_grid_defaults": grid_defaults,
            "limits": {
                "max_storage_buffer_binding_size": l.max_storage_buffer_binding_size,
                "max_buffer_size": l.max_buffer_size,
                "max_storage_buffers_per_shader_stage": l.max_storage_buffers_per_shader_stage,
                "max_compute_workgroup_storage_size": l.max_compute_workgroup_storage_size,
                "max_compute_invocations_per_workgroup": l.max_compute_invocations_per_workgroup,
                "max_compute_workgroups_per_dimension": l.max_compute_workgroups_per_dimension,
            },
        });
        println!("{value}");
        return Ok(());
    }
    println!("adapter: {}", gpu.describe());
    println!(
        "camera grid defaults: {tile}x{tile} tiles, k = {k}, {slices} {spacing} slices, {trace} trace, near clip {near}",
        tile = grid_defaults["tile_size"],
        near = gridrt::render::DEFAULT_NEAR_CLIP,
        k = grid_defaults["tiles_per_group"],
        slices = grid_defaults["slices"],
        spacing = grid_defaults["slice_spacing"].as_str().unwrap_or_default(),
        trace = grid_defaults["trace_variant"].as_str().unwrap_or_default(),
    );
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
    println!(
        "subgroups: {}",
        if gpu.supports_subgroups() {
            "yes"
        } else {
            "no"
        }
    );
    let items = match primitives.scan_kernels {
        gridrt::internals::primitives::ScanKernels::Chunked => primitives.chunk_items,
        gridrt::internals::primitives::ScanKernels::Subgroup => primitives.subgroup_items,
    };
    println!(
        "primitives: {} scans, {items} elements per invocation, {} invocations per workgroup; \
         compaction {} elements per invocation; radix sort {} pairs per invocation",
        primitives.scan_kernels.name(),
        primitives.workgroup_size,
        primitives.chunk_items,
        primitives.sort_items
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (name, result) = match cli.command {
        Command::Render(args) => ("render", render(args)),
        Command::Trace(args) => ("trace", trace(args)),
        Command::Info { scene, json } => ("info", info(scene, json)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("gridrt {name}: {message}");
            ExitCode::FAILURE
        }
    }
}
