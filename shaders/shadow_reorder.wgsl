// Shadow-ray reordering and load balancing, the paper's Algorithm 1 (CPU model of the chunks:
// `shadow::shadow_reorder::chunk_starts`). Between these kernels the primitives run:
//
//   map_rays            each ray's light-grid tile (clamped to the grid) as its sort key
//   RadixSort           (tile, pixel) pairs by tile
//   mark_tiles          head flag where the tile changes
//   Scan (segmented)    of ones: each ray's rank within its tile
//   mark_chunks         a chunk starts at every r-th ray of a tile; per tile head, the
//                       tile's triangle pairs, reduced to the largest
//   Compaction          the chunk heads: one entry per chunk, its first sorted ray
//   prepare_trace       one workgroup per chunk and triangle range, indirect
//
// A chunk ends where the next one starts (or at the last ray), so it holds at most r rays.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"
#import "shared/shadow_ray.wgsl"

// Rays per chunk (the paper's r).
override CHUNK: u32 = 64u;
// Triangles one trace workgroup tests at most (`shadow_trace.wgsl`'s loop bound).
const TRIANGLE_RANGE: u32 = 4096u;

// Words of `trace_info`.
const INFO_RANGES: u32 = 0u;
const INFO_CHUNKS: u32 = 1u;
const INFO_RAYS: u32 = 2u;
const INFO_LARGEST_TILE: u32 = 3u;

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> config: GridConfig;
@group(0) @binding(2) var<uniform> params: ShadowParams;
@group(0) @binding(3) var<storage, read> ray_count: array<u32>;
@group(0) @binding(4) var<storage, read> ray_pixels: array<u32>;
@group(0) @binding(5) var<storage, read> rays: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> tile_keys: array<u32>;
@group(0) @binding(7) var<storage, read_write> tile_rays: array<u32>;
@group(0) @binding(8) var<storage, read_write> tile_heads: array<u32>;
@group(0) @binding(9) var<storage, read> ranks: array<u32>;
@group(0) @binding(10) var<storage, read_write> chunk_heads: array<u32>;
@group(0) @binding(11) var<storage, read> cell_ranges: array<vec2<u32>>;
@group(0) @binding(12) var<storage, read_write> trace_info: array<atomic<u32>>;
@group(0) @binding(13) var<storage, read> chunk_count: array<u32>;
@group(0) @binding(14) var<storage, read_write> dispatch_args: array<u32>;

fn ray_index(lid: u32, wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
}

@compute @workgroup_size(1)
fn begin_reorder() {
    atomicStore(&trace_info[INFO_LARGEST_TILE], 0u);
}

// The tile of a light-grid coordinate, clamped to the grid.
fn tile_of(position: f32, tile_count: u32) -> u32 {
    return min(u32(floor(max(position, 0.0) / f32(config.tile_size))), tile_count - 1u);
}

@compute @workgroup_size(GROUP_SIZE)
fn map_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let i = ray_index(lid, wid, nwg);
    if i >= ray_count[0] {
        return;
    }
    let pixel = ray_pixels[i];
    // Every point of the ray lies in this direction from the light.
    let angles = spherical_angles(camera, rays[pixel].xyz - camera.eye);
    let tile_x = tile_of(x_of_azimuth(camera, angles.x), config.tiles_x);
    let tile_y = tile_of(y_of_elevation(camera, angles.y), config.tiles_y);
    tile_keys[i] = tile_y * config.tiles_x + tile_x;
    tile_rays[i] = pixel;
}

@compute @workgroup_size(GROUP_SIZE)
fn mark_tiles(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = ray_index(lid, wid, nwg);
    if i >= ray_count[0] {
        return;
    }
    tile_heads[i] = select(0u, 1u, i == 0u || tile_keys[i] != tile_keys[i - 1u]);
}

// Pairs of a tile over all its slices: its cells are consecutive keys, so consecutive runs.
fn tile_pairs(tile: u32) -> u32 {
    var lo = 0xffffffffu;
    var hi = 0u;
    for (var s = 0u; s < config.slices; s++) {
        let range = cell_ranges[tile * config.slices + s];
        if range.y > range.x {
            lo = min(lo, range.x);
            hi = max(hi, range.y);
        }
    }
    return select(0u, hi - lo, hi > lo);
}

@compute @workgroup_size(GROUP_SIZE)
fn mark_chunks(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = ray_index(lid, wid, nwg);
    if i >= ray_count[0] {
        return;
    }
    chunk_heads[i] = select(0u, 1u, ranks[i] % CHUNK == 0u);
    if tile_heads[i] != 0u {
        atomicMax(&trace_info[INFO_LARGEST_TILE], tile_pairs(tile_keys[i]));
    }
}

// Every chunk gets as many workgroups as the largest tile has triangle ranges (the z
// dimension); a workgroup past its own tile's triangles returns at once.
@compute @workgroup_size(1)
fn prepare_trace() {
    let chunks = chunk_count[0];
    let ranges = max(1u, div_ceil(atomicLoad(&trace_info[INFO_LARGEST_TILE]), TRIANGLE_RANGE));
    atomicStore(&trace_info[INFO_RANGES], ranges);
    atomicStore(&trace_info[INFO_CHUNKS], chunks);
    atomicStore(&trace_info[INFO_RAYS], ray_count[0]);
    // Chunks fold into x and y, triangle ranges go along z (at most 65535: tiles of up to
    // 2^28 pairs, far beyond any pair capacity).
    let args = vec3<u32>(fold_dispatch(chunks).xy, min(ranges, MAX_WORKGROUPS_PER_DIMENSION));
    dispatch_args[3] = args.x;
    dispatch_args[4] = args.y;
    dispatch_args[5] = args.z;
}
