//! Writing frames to disk: 8-bit sRGB PNG, linear float EXR, and a multi-layer AOV EXR.

use std::path::{Path, PathBuf};

use crate::render::Frame;

/// Why a frame could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// PNG encoding or the file write failed.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

fn write_error(path: &Path, message: impl ToString) -> ExportError {
    ExportError::Write {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

/// Writes the frame's 8-bit sRGB image as PNG.
pub fn write_png(path: &Path, frame: &Frame) -> Result<(), ExportError> {
    image::save_buffer_with_format(
        path,
        &frame.rgba8,
        frame.width,
        frame.height,
        image::ColorType::Rgba8,
        image::ImageFormat::Png,
    )
    .map_err(|e| write_error(path, e))
}

/// RLE in 64x64 tiles, written in increasing order: exr compresses blocks in parallel, and
/// with its default unspecified line order it writes them as they finish, so the same frame
/// would give different bytes from run to run.
const EXR_ENCODING: exr::prelude::Encoding = exr::prelude::Encoding {
    line_order: exr::prelude::LineOrder::Increasing,
    ..exr::prelude::Encoding::FAST_LOSSLESS
};

/// Writes the frame's linear radiance as an RGBA float EXR.
pub fn write_exr(path: &Path, frame: &Frame) -> Result<(), ExportError> {
    use exr::prelude::*;
    let width = frame.width as usize;
    let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
        let [r, g, b, a] = frame.linear[y * width + x];
        (r, g, b, a)
    });
    Image::from_encoded_channels((width, frame.height as usize), EXR_ENCODING, channels)
        .write()
        .to_file(path)
        .map_err(|e| write_error(path, e))
}

/// Writes the AOVs as one EXR with layers `depth` (Z, f32, +inf for a miss), `prim` (id, u32,
/// u32::MAX for a miss), `normal` (X, Y, Z, f32), `heat` (count, u32: triangles tested) and
/// `shadow` (count, u32: lights that see the point, i.e. reach it and are not occluded), and
/// with bounces `bounce1.prim` (id, u32: the triangle the pixel's first secondary ray hits,
/// u32::MAX for a miss or no secondary ray) and `bounce1.depth` (Z, f32: its distance along
/// the unit secondary direction, +inf likewise).
pub fn write_aov_exr(path: &Path, frame: &Frame) -> Result<(), ExportError> {
    use exr::prelude::*;
    let size = Vec2(frame.width as usize, frame.height as usize);
    let aovs = &frame.aovs;
    let layer = |name: &str, channels: Vec<AnyChannel<FlatSamples>>| {
        Layer::new(
            size,
            LayerAttributes::named(name),
            EXR_ENCODING,
            AnyChannels::sort(channels.into()),
        )
    };
    let normal_axis = |axis: usize| FlatSamples::F32(aovs.normal.iter().map(|n| n[axis]).collect());
    let mut layers = vec![
        layer(
            "depth",
            vec![AnyChannel::new("Z", FlatSamples::F32(aovs.depth.clone()))],
        ),
        layer(
            "prim",
            vec![AnyChannel::new("id", FlatSamples::U32(aovs.prim.clone()))],
        ),
        layer(
            "normal",
            vec![
                AnyChannel::new("X", normal_axis(0)),
                AnyChannel::new("Y", normal_axis(1)),
                AnyChannel::new("Z", normal_axis(2)),
            ],
        ),
        layer(
            "heat",
            vec![AnyChannel::new(
                "count",
                FlatSamples::U32(aovs.heat.clone()),
            )],
        ),
        layer(
            "shadow",
            vec![AnyChannel::new(
                "count",
                FlatSamples::U32(aovs.shadow.clone()),
            )],
        ),
    ];
    if !aovs.bounce1_prim.is_empty() {
        layers.push(layer(
            "bounce1.prim",
            vec![AnyChannel::new(
                "id",
                FlatSamples::U32(aovs.bounce1_prim.clone()),
            )],
        ));
        layers.push(layer(
            "bounce1.depth",
            vec![AnyChannel::new(
                "Z",
                FlatSamples::F32(aovs.bounce1_depth.clone()),
            )],
        ));
    }
    let image = Image::from_layers(
        ImageAttributes::new(IntegerBounds::from_dimensions(size)),
        layers,
    );
    image
        .write()
        .to_file(path)
        .map_err(|e| write_error(path, e))
}

/// The image format an output path asks for, from its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit sRGB PNG.
    Png,
    /// Linear float RGBA EXR.
    Exr,
}

impl ImageFormat {
    /// The format of `path` (`.png` or `.exr`, any case), `None` for anything else.
    pub fn from_path(path: &str) -> Option<ImageFormat> {
        let extension = Path::new(path).extension()?.to_str()?.to_ascii_lowercase();
        match extension.as_str() {
            "png" => Some(ImageFormat::Png),
            "exr" => Some(ImageFormat::Exr),
            _ => None,
        }
    }
}

/// `pattern` with its first run of `#` replaced by the zero-padded frame number.
pub fn frame_path(pattern: &str, frame: usize) -> PathBuf {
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

/// The AOV file written beside an image: `name_aov.exr`.
pub fn aov_path(image: &Path) -> PathBuf {
    image.with_file_name(format!(
        "{}_aov.exr",
        image
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("frame")
    ))
}

/// One part of a render farm's work: frame `f` belongs to shard `f mod count`, so shards
/// `0..count` together render every requested frame exactly once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: u32,
    /// Shards in all, at least 1.
    pub count: u32,
}

/// Why a shard specification is not `I/N` with `0 <= I < N`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("shard {spec:?}: {reason}")]
pub struct ShardError {
    /// What was given.
    pub spec: String,
    /// What is wrong with it.
    pub reason: &'static str,
}

impl Shard {
    /// The whole run as one shard.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether frame number `frame` is this shard's.
    pub fn contains(&self, frame: usize) -> bool {
        frame % self.count as usize == self.index as usize
    }

    /// This shard's frames of `frames`, in order.
    pub fn select(self, frames: impl IntoIterator<Item = usize>) -> impl Iterator<Item = usize> {
        frames.into_iter().filter(move |&f| self.contains(f))
    }
}

impl std::str::FromStr for Shard {
    type Err = ShardError;

    fn from_str(spec: &str) -> Result<Shard, ShardError> {
        let error = |reason| ShardError {
            spec: spec.to_string(),
            reason,
        };
        let (index, count) = spec
            .split_once('/')
            .ok_or_else(|| error("expected I/N, such as 0/4"))?;
        let number = |v: &str| {
            v.trim()
                .parse::<u32>()
                .map_err(|_| error("I and N must be whole numbers"))
        };
        let (index, count) = (number(index)?, number(count)?);
        if count == 0 {
            return Err(error("N must be at least 1"));
        }
        if index >= count {
            return Err(error("I must be below N (shards are numbered from 0)"));
        }
        Ok(Shard { index, count })
    }
}

/// How [`export_frames`] writes frames.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// Output path pattern: `####` becomes the zero-padded frame number; `.png` or `.exr`.
    pub out: String,
    /// Also write `name_aov.exr` with depth, prim, normal and heat.
    pub aov: bool,
    /// Submit frame N+1 before reading frame N back (false: one frame at a time).
    pub pipelined: bool,
    /// Threads encoding and writing files (at least 1).
    pub workers: usize,
    /// Rendered frames waiting for a writer at most; rendering waits when it is full, so
    /// memory stays flat however many frames there are.
    pub queue_depth: usize,
    /// Render the remaining frames after a failure (false: stop at the first).
    pub keep_going: bool,
}

impl ExportOptions {
    /// Pipelined, with a writer per core (up to four) and a queue of twice that, stopping at
    /// the first failure.
    pub fn new(out: impl Into<String>) -> ExportOptions {
        let workers = std::thread::available_parallelism()
            .map(|n| n.get().min(4))
            .unwrap_or(2);
        ExportOptions {
            out: out.into(),
            aov: false,
            pipelined: true,
            workers,
            queue_depth: 2 * workers,
            keep_going: false,
        }
    }
}

/// One frame to render: its number (for the file name), scene time and camera override.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRequest {
    /// Frame number.
    pub number: usize,
    /// Scene time, seconds.
    pub time: f32,
    /// Replaces the scene's camera for this frame.
    pub camera: Option<crate::scene::Camera>,
}

/// What made a frame fail.
#[derive(Debug, thiserror::Error)]
pub enum FrameFailureCause {
    /// Rendering it failed.
    #[error("{0}")]
    Render(#[from] crate::error::GpuError),
    /// Writing its files failed.
    #[error("{0}")]
    Write(#[from] ExportError),
}

/// A frame that failed: its number and why.
#[derive(Debug, thiserror::Error)]
#[error("frame {frame}: {cause}")]
pub struct FrameFailure {
    /// The frame number.
    pub frame: usize,
    /// Why.
    pub cause: FrameFailureCause,
}

/// What [`export_frames`] reports as frames finish.
#[derive(Debug)]
pub enum FrameEvent<'a> {
    /// A frame's files are on disk.
    Written {
        /// The frame number.
        frame: usize,
        /// The files written (the image, then the AOVs if asked for).
        paths: &'a [PathBuf],
        /// Its timings and counters.
        stats: &'a crate::render::FrameStats,
    },
    /// A frame failed.
    Failed(&'a FrameFailure),
}

/// The outcome of [`export_frames`].
#[derive(Debug, Default)]
pub struct ExportSummary {
    /// Frames whose files were written.
    pub written: usize,
    /// Frames that failed, in the order noticed.
    pub failures: Vec<FrameFailure>,
    /// Whether frames were left unrendered after a failure (without `keep_going`).
    pub stopped: bool,
}

/// Writes `frame` as the files `options` asks for, returning their paths.
pub fn write_frame(
    frame: &Frame,
    number: usize,
    options: &ExportOptions,
) -> Result<Vec<PathBuf>, ExportError> {
    let path = frame_path(&options.out, number);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| write_error(dir, e))?;
    }
    match ImageFormat::from_path(&options.out) {
        Some(ImageFormat::Png) => write_png(&path, frame)?,
        Some(ImageFormat::Exr) => write_exr(&path, frame)?,
        None => return Err(write_error(&path, "the name must end in .png or .exr")),
    }
    let mut paths = vec![path];
    if options.aov {
        let aovs = aov_path(&paths[0]);
        write_aov_exr(&aovs, frame)?;
        paths.push(aovs);
    }
    Ok(paths)
}

/// What the frames' files need read back: the image in the file's format, heat for the
/// statistics, the AOVs if asked for.
pub fn readback_for(options: &ExportOptions) -> crate::render::Readback {
    let format = ImageFormat::from_path(&options.out);
    crate::render::Readback {
        image: format == Some(ImageFormat::Png),
        radiance: format == Some(ImageFormat::Exr),
        aovs: options.aov,
        heat: true,
    }
}

struct WriteJob {
    number: usize,
    frame: Frame,
}

/// Renders `frames` of `scene` and writes each with [`write_frame`] on worker threads,
/// calling `on_event` (on this thread) as each frame is written or fails.
///
/// Pipelined, frame N+1 is recorded and submitted before frame N is read back, and files are
/// encoded while later frames render. A failure stops the run cleanly: frames already
/// rendered are still written, no new frame starts (unless `keep_going`). The renderer's
/// readback is set to [`readback_for`] and its camera override to each frame's.
pub fn export_frames(
    renderer: &mut crate::render::Renderer<'_>,
    scene: &crate::scene::Scene,
    frames: impl IntoIterator<Item = FrameRequest>,
    options: &ExportOptions,
    mut on_event: impl FnMut(FrameEvent<'_>),
) -> ExportSummary {
    use std::sync::mpsc;
    renderer.set_readback(readback_for(options));
    let (job_sender, job_receiver) = mpsc::sync_channel::<WriteJob>(options.queue_depth.max(1));
    let job_receiver = std::sync::Mutex::new(job_receiver);
    type Written = (
        usize,
        crate::render::FrameStats,
        Result<Vec<PathBuf>, ExportError>,
    );
    let (done_sender, done_receiver) = mpsc::channel::<Written>();
    let mut summary = ExportSummary::default();
    std::thread::scope(|threads| {
        for _ in 0..options.workers.max(1) {
            let done_sender = done_sender.clone();
            let job_receiver = &job_receiver;
            threads.spawn(move || loop {
                let job = job_receiver.lock().expect("writer queue poisoned").recv();
                let Ok(WriteJob { number, frame }) = job else {
                    return;
                };
                let written = write_frame(&frame, number, options);
                if done_sender.send((number, frame.stats, written)).is_err() {
                    return;
                }
            });
        }
        drop(done_sender);
        let report = |summary: &mut ExportSummary,
                      on_event: &mut dyn FnMut(FrameEvent<'_>),
                      (frame, stats, written): Written| match written {
            Ok(paths) => {
                summary.written += 1;
                on_event(FrameEvent::Written {
                    frame,
                    paths: &paths,
                    stats: &stats,
                });
            }
            Err(e) => fail(
                summary,
                on_event,
                FrameFailure {
                    frame,
                    cause: e.into(),
                },
            ),
        };
        let mut render_failures = Vec::new();
        let complete = |renderer: &mut crate::render::Renderer<'_>,
                        (request, pending): (FrameRequest, crate::render::PendingFrame),
                        render_failures: &mut Vec<FrameFailure>| {
            match renderer.finish(scene, pending) {
                Ok(mut frame) => {
                    frame.stats.time = request.time;
                    // Blocks while the queue is full: rendering waits for the writers.
                    let _ = job_sender.send(WriteJob {
                        number: request.number,
                        frame,
                    });
                }
                Err(e) => render_failures.push(FrameFailure {
                    frame: request.number,
                    cause: e.into(),
                }),
            }
        };
        let mut in_flight = None;
        for request in frames {
            renderer.set_camera(request.camera);
            let submitted = renderer.submit(scene, request.time);
            if let Some(previous) = in_flight.take() {
                complete(renderer, previous, &mut render_failures);
            }
            let failed_before = !render_failures.is_empty() || !summary.failures.is_empty();
            if failed_before && !options.keep_going {
                break;
            }
            match submitted {
                Ok(pending) => in_flight = Some((request, pending)),
                Err(e) => render_failures.push(FrameFailure {
                    frame: request.number,
                    cause: e.into(),
                }),
            }
            if !options.pipelined {
                if let Some(current) = in_flight.take() {
                    complete(renderer, current, &mut render_failures);
                }
            }
            for failure in render_failures.drain(..) {
                fail(&mut summary, &mut on_event, failure);
            }
            while let Ok(written) = done_receiver.try_recv() {
                report(&mut summary, &mut on_event, written);
            }
            if !summary.failures.is_empty() && !options.keep_going {
                break;
            }
        }
        let stopping = !render_failures.is_empty() || !summary.failures.is_empty();
        match in_flight.take() {
            Some(_) if stopping && !options.keep_going => summary.stopped = true,
            Some(current) => complete(renderer, current, &mut render_failures),
            None => {}
        }
        for failure in render_failures.drain(..) {
            fail(&mut summary, &mut on_event, failure);
        }
        drop(job_sender);
        // The writers finish the queued frames, then their channel closes.
        for written in done_receiver.iter() {
            report(&mut summary, &mut on_event, written);
        }
    });
    summary
}

fn fail(
    summary: &mut ExportSummary,
    on_event: &mut dyn FnMut(FrameEvent<'_>),
    failure: FrameFailure,
) {
    on_event(FrameEvent::Failed(&failure));
    summary.failures.push(failure);
}
