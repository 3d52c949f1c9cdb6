//! The renderer: the frame's passes, shading, and the frames it returns.

mod shading;

pub use shading::{cpu as shading_cpu, ShadeParams, Shading, ShadingOptions, TextureInfo};
