//! The renderer: the frame's passes, shading, and the frames it returns.

mod shading;

pub use shading::{ShadeParams, Shading, ShadingOptions, TextureInfo};
