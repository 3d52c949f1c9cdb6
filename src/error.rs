//! Typed errors of the GPU layer.

/// Everything that can go wrong while setting up or driving the GPU.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter of the enabled backends could be created.
    #[error(
        "no GPU adapter found (backends tried: {backends}). Install a Vulkan driver \
         (Debian/Ubuntu: `apt-get install mesa-vulkan-drivers` gives the lavapipe CPU device) \
         or try `WGPU_BACKEND=gl`"
    )]
    NoAdapter {
        /// The backends that were enabled.
        backends: String,
    },
    /// `WGPU_ADAPTER_NAME` named an adapter that does not exist.
    #[error("WGPU_ADAPTER_NAME={wanted:?} matches no adapter; available: {available}")]
    AdapterNotFound {
        /// The requested name (case-insensitive substring).
        wanted: String,
        /// Names of the adapters that exist.
        available: String,
    },
    /// The adapter refused the device request.
    #[error("the adapter refused to create a device: {0}")]
    RequestDevice(#[from] wgpu::RequestDeviceError),
    /// A shader failed to compose, parse or validate.
    #[error("shader {name}: {message}")]
    Shader {
        /// Shader path relative to `shaders/`.
        name: String,
        /// What went wrong, with source location where known.
        message: String,
    },
    /// A kernel was given the wrong set of buffers.
    #[error("kernel {kernel}: {message}")]
    Binding {
        /// `shader:entry_point`.
        kernel: String,
        /// Which binding is missing, unknown or duplicated.
        message: String,
    },
    /// A requested capacity does not fit the device.
    #[error("{what}: {requested} bytes exceed the device limit of {limit} bytes")]
    CapacityTooLarge {
        /// The buffer that was being sized.
        what: &'static str,
        /// Requested size in bytes.
        requested: u64,
        /// The device's limit in bytes.
        limit: u64,
    },
    /// Camera-grid parameters the grid cannot be built with.
    #[error("camera grid: {0}")]
    CameraGrid(#[from] crate::camera_grid::CameraGridError),
    /// An argument is out of its documented range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// wgpu reported a validation or out-of-memory error.
    #[error("GPU error in {context}: {message}")]
    Device {
        /// What was being done.
        context: String,
        /// wgpu's message.
        message: String,
    },
    /// Something only an untiled frame has, asked of a renderer whose frames are tiled.
    #[error(
        "{what} needs an untiled frame, but {width}x{height} frames are rendered in {tiles} \
         tiles of {tile_width}x{tile_height} (one storage binding of this device, or \
         RenderOptions::max_tile_pixels, holds no more): use the frame read back to the CPU"
    )]
    TiledFrame {
        /// What was asked for.
        what: &'static str,
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
        /// Tiles per frame.
        tiles: u32,
        /// Width of a tile.
        tile_width: u32,
        /// Height of a tile.
        tile_height: u32,
    },
    /// A scene whose per-triangle or per-vertex buffers exceed what they may hold: one
    /// storage binding, or two windows of one buffer for triangle corners and rest vertices.
    #[error(
        "the scene has {count} {what}s; at {bytes_each} bytes each their buffer needs {needed} \
         bytes, but it may hold at most {limit} bytes on this device (one storage binding, two \
         windows of one buffer for triangle corners and rest vertices), so at most {max_count} \
         {what}s fit"
    )]
    SceneTooLarge {
        /// "triangle" or "vertex".
        what: &'static str,
        /// How many the scene has.
        count: u64,
        /// Bytes each takes in the largest buffer.
        bytes_each: u64,
        /// Bytes the buffer would need.
        needed: u64,
        /// The most bytes that buffer may hold on this device.
        limit: u64,
        /// The most that fit.
        max_count: u64,
    },
    /// A device handed to [`crate::Gpu::from_device`] lacks a limit or feature gridrt needs.
    #[error(
        "the device cannot run gridrt: {missing} (request the adapter's limits, e.g. \
         `required_limits: adapter.limits()`, or at least `Gpu::required_limits()`)"
    )]
    UnsuitableDevice {
        /// Each missing limit with what it is and what is needed.
        missing: String,
    },
    /// Waiting for the device failed (lost device, timeout).
    #[error("waiting for the GPU failed: {0}")]
    Poll(#[from] wgpu::PollError),
    /// Mapping a buffer for reading failed.
    #[error("mapping a buffer for readback failed: {0}")]
    Map(#[from] wgpu::BufferAsyncError),
}

/// Result alias of the GPU layer.
pub type GpuResult<T> = Result<T, GpuError>;
