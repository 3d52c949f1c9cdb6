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
    /// An image whose per-pixel buffers do not fit one storage binding of the device.
    #[error(
        "a {width}x{height} image needs {bytes_per_pixel} bytes a pixel in one buffer (hits, \
         radiance, normals), {needed} bytes, but one storage binding holds at most {limit} bytes \
         on this device: the largest image has {max_pixels} pixels, such as {suggested_width}x\
         {suggested_height} at this aspect ratio (a device with a larger \
         max_storage_buffer_binding_size, shown by `gridrt info`, renders larger ones)"
    )]
    ImageTooLarge {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Bytes a pixel of the largest per-pixel buffer.
        bytes_per_pixel: u64,
        /// Bytes that buffer would need.
        needed: u64,
        /// The device's largest storage binding, bytes.
        limit: u64,
        /// The most pixels an image may have on this device.
        max_pixels: u64,
        /// A width that fits, at the requested aspect ratio.
        suggested_width: u32,
        /// The matching height.
        suggested_height: u32,
    },
    /// A scene whose per-triangle or per-vertex buffers do not fit one storage binding.
    #[error(
        "the scene has {count} {what}s; at {bytes_each} bytes each their buffer needs {needed} \
         bytes, but one storage binding holds at most {limit} bytes on this device, so at most \
         {max_count} {what}s fit"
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
        /// The device's largest storage binding, bytes.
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
