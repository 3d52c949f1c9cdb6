// What Algorithm 1 (`shadow_reorder.wgsl`) hands the shadow trace (`shadow_trace.wgsl`).

// Triangles one trace workgroup tests at most (the trace's loop bound): the reorder sizes the
// dispatch's z dimension by it.
const TRIANGLE_RANGE: u32 = 4096u;

// Words of `trace_info`.
const INFO_RANGES: u32 = 0u;
const INFO_CHUNKS: u32 = 1u;
const INFO_RAYS: u32 = 2u;
const INFO_LARGEST_TILE: u32 = 3u;
