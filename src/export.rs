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

/// Writes the frame's linear radiance as an RGBA float EXR.
pub fn write_exr(path: &Path, frame: &Frame) -> Result<(), ExportError> {
    let width = frame.width as usize;
    exr::prelude::write_rgba_file(path, width, frame.height as usize, |x, y| {
        let [r, g, b, a] = frame.linear[y * width + x];
        (r, g, b, a)
    })
    .map_err(|e| write_error(path, e))
}

/// Writes the AOVs as one EXR with layers `depth` (Z, f32, +inf for a miss), `prim` (id, u32,
/// u32::MAX for a miss), `normal` (X, Y, Z, f32), `heat` (count, u32: triangles tested) and
/// `shadow` (count, u32: lights that see the point, i.e. reach it and are not occluded).
pub fn write_aov_exr(path: &Path, frame: &Frame) -> Result<(), ExportError> {
    use exr::prelude::*;
    let size = Vec2(frame.width as usize, frame.height as usize);
    let aovs = &frame.aovs;
    let layer = |name: &str, channels: Vec<AnyChannel<FlatSamples>>| {
        Layer::new(
            size,
            LayerAttributes::named(name),
            Encoding::FAST_LOSSLESS,
            AnyChannels::sort(channels.into()),
        )
    };
    let normal_axis = |axis: usize| FlatSamples::F32(aovs.normal.iter().map(|n| n[axis]).collect());
    let layers = vec![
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
    let image = Image::from_layers(
        ImageAttributes::new(IntegerBounds::from_dimensions(size)),
        layers,
    );
    image
        .write()
        .to_file(path)
        .map_err(|e| write_error(path, e))
}
