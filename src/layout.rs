//! GPU-visible structs, declared once in Rust and checked against the WGSL.
//!
//! [`gpu_struct!`] declares a `#[repr(C)]` Pod struct and records its field names and offsets;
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
        impl $crate::layout::GpuStruct for $name {
            const WGSL_NAME: &'static str = stringify!($name);
            const FIELDS: &'static [(&'static str, usize)] =
                &[$((stringify!($field), ::core::mem::offset_of!($name, $field))),*];
        }
    };
}

/// Every struct shared with WGSL; the layout test checks each against the shaders.
pub fn all_gpu_structs() -> Vec<StructLayout> {
    vec![
        StructLayout::of::<crate::primitives::ScanLevel>(),
        StructLayout::of::<crate::primitives::SortPass>(),
        StructLayout::of::<crate::reference::TriangleTransform>(),
        StructLayout::of::<crate::reference::RayHit>(),
        StructLayout::of::<crate::camera_grid::gpu::GpuCamera>(),
        StructLayout::of::<crate::camera_grid::gpu::GridConfig>(),
        StructLayout::of::<crate::camera_grid::gpu::SliceBounds>(),
        StructLayout::of::<crate::camera_grid::gpu::GpuFootprint>(),
        StructLayout::of::<crate::camera_grid::gpu::GpuCellSpan>(),
        StructLayout::of::<crate::camera_grid::gpu::BruteForceParams>(),
    ]
}
