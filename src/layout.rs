//! GPU-visible structs, declared once in Rust and checked against the WGSL.
//!
//! [`gpu_struct!`](crate::gpu_struct) declares a `#[repr(C)]` Pod struct and records its field names and offsets;
//! a test walks every shader with naga and requires each WGSL struct of the same name to have
//! the same members at the same offsets and the same size.

/// A struct shared with WGSL: its name there and its Rust field layout.
pub trait GpuStruct: bytemuck::Pod {
    /// The WGSL struct name (the same as the Rust name).
    const WGSL_NAME: &'static str;
    /// `(field name, byte offset)` in declaration order.
    const FIELDS: &'static [(&'static str, usize)];
}

/// The layout of one GPU struct, for the cross-check against WGSL.
#[derive(Debug, Clone, Copy)]
pub struct StructLayout {
    /// WGSL struct name.
    pub name: &'static str,
    /// `(field name, byte offset)` in order.
    pub fields: &'static [(&'static str, usize)],
    /// `size_of` in Rust.
    pub size: usize,
}

impl StructLayout {
    /// The layout of `T`.
    pub fn of<T: GpuStruct>() -> Self {
        StructLayout {
            name: T::WGSL_NAME,
            fields: T::FIELDS,
            size: std::mem::size_of::<T>(),
        }
    }
}

/// Declares a struct shared with WGSL (`#[repr(C)]`, Pod, with its layout recorded).
#[macro_export]
macro_rules! gpu_struct {
    ($(#[$meta:meta])* pub struct $name:ident { $($(#[$fmeta:meta])* pub $field:ident : $ty:ty),* $(,)? }) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $name { $($(#[$fmeta])* pub $field: $ty),* }
        $crate::impl_gpu_struct!($name, stringify!($name), [$($field),*]);
    };
}

/// Records the layout of an existing `#[repr(C)]` Pod struct whose WGSL twin is named
/// `$wgsl_name`; list every field in order.
#[macro_export]
macro_rules! impl_gpu_struct {
    ($name:ty, $wgsl_name:expr, [$($field:ident),* $(,)?]) => {
        impl $crate::layout::GpuStruct for $name {
            const WGSL_NAME: &'static str = $wgsl_name;
            const FIELDS: &'static [(&'static str, usize)] =
                &[$((stringify!($field), ::core::mem::offset_of!($name, $field))),*];
        }
    };
}

crate::impl_gpu_struct!(
    crate::scene::DeformVertex,
    "DeformVertex",
    [
        position,
        morph_base,
        normal,
        morph_count,
        uv,
        weight_base,
        _padding,
        joints,
        weights
    ]
);
crate::impl_gpu_struct!(
    crate::scene::MorphDelta,
    "MorphDelta",
    [position, _padding0, normal, _padding1]
);
crate::impl_gpu_struct!(crate::scene::Triangle, "Triangle", [indices, material]);
crate::impl_gpu_struct!(crate::reference::RayHit, "RayHit", [t, triangle, u, v]);
crate::impl_gpu_struct!(
    crate::scene::GpuLight,
    "GpuLight",
    [position, kind, direction, range, color, intensity, cos_inner, cos_outer, _padding]
);
crate::impl_gpu_struct!(
    crate::scene::GpuMaterial,
    "GpuMaterial",
    [
        base_color,
        texture,
        specular,
        shininess,
        mirror,
        transmission,
        emission,
        ior,
        double_sided,
        _padding
    ]
);

/// Every struct shared with WGSL; the layout test checks each against the shaders.
pub fn all_gpu_structs() -> Vec<StructLayout> {
    vec![
        StructLayout::of::<crate::primitives::ScanLevel>(),
        StructLayout::of::<crate::primitives::SortPass>(),
        StructLayout::of::<crate::primitives::CompactParams>(),
        StructLayout::of::<crate::frame_setup::DeformParams>(),
        StructLayout::of::<crate::frame_setup::SetupParams>(),
        StructLayout::of::<crate::scene::DeformVertex>(),
        StructLayout::of::<crate::scene::MorphDelta>(),
        StructLayout::of::<crate::scene::Triangle>(),
        StructLayout::of::<crate::reference::RayHit>(),
        StructLayout::of::<crate::scene::GpuLight>(),
        StructLayout::of::<crate::scene::GpuMaterial>(),
        StructLayout::of::<crate::render::ShadeParams>(),
        StructLayout::of::<crate::render::TextureInfo>(),
        StructLayout::of::<crate::camera_grid::gpu::GpuCamera>(),
        StructLayout::of::<crate::camera_grid::gpu::GridConfig>(),
        StructLayout::of::<crate::camera_grid::gpu::SliceBounds>(),
        StructLayout::of::<crate::camera_grid::gpu::GpuBinnedSpan>(),
        StructLayout::of::<crate::camera_grid::gpu::BruteForceParams>(),
        StructLayout::of::<crate::uniform_grid::Ray>(),
        StructLayout::of::<crate::uniform_grid::UniformGridInfo>(),
        StructLayout::of::<crate::uniform_grid::UniformGridParams>(),
        StructLayout::of::<crate::uniform_grid::ivw::IvwParams>(),
        StructLayout::of::<crate::uniform_grid::ec::EcParams>(),
        StructLayout::of::<crate::lbvh::LbvhNode>(),
        StructLayout::of::<crate::lbvh::LbvhParams>(),
        StructLayout::of::<crate::lbvh::TraceParams>(),
        StructLayout::of::<crate::shadow::ShadowParams>(),
        StructLayout::of::<crate::secondary::BounceParams>(),
        StructLayout::of::<crate::secondary::PathInfo>(),
    ]
}
