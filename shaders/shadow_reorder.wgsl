// Shadow-ray reordering and load balancing, the paper's Algorithm 1 (CPU model of the chunks:
// `shadow::shadow_reorder::chunk_starts`), as a counting sort by light tile (like the camera
// grid's counting sort by cell). Between these kernels the primitives run:
//
//   clear_tiles         every tile's ray count to 0
//   map_rays            each ray's light-grid tile (clamped to the grid) from its angles
//                       (`bound_rays` of the fit); its rank in the tile is the tile counter's
//                       atomicAdd
//   count_chunks        per tile: its chunks (ceil(rays / r)); per non-empty tile, its
//                       triangle pairs, reduced to the largest
//   Scan (twice)        of the tile counts (where each tile's rays start) and of the tile
//                       chunks (where each tile's chunks start)
//   scatter_rays        each ray to its tile's start plus its rank; every r-th rank of a
//                       tile starts a chunk
//   prepare_trace       one workgroup per chunk and triangle range, indirect
//
// A chunk ends where the next one starts (or at the last ray), so it holds at most r rays.
// The sorted tiles, the chunk starts and every count are those of a stable sort; only the
// order of a tile's rays follows the atomics' interleaving, and no result depends on it: a
// ray's shadow test is its own any-hit against its tile's triangles, none of which past its
// own origin's slice can occlude it, so the shadow mask does not depend on which rays share
// a chunk.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"
#import "shared/shadow_ray.wgsl"
#import "shared/shadow_trace_info.wgsl"

// Rays per chunk (the paper's r).
override CHUNK: u32 = 64u;

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> config: GridConfig;
@group(0) @binding(2) var<uniform> params: ShadowParams;
@group(0) @binding(3) var<storage, read> ray_count: array<u32>;
@group(0) @binding(4) var<storage, read> ray_pixels: array<u32>;
// Per ray: its azimuth and elevation in the light grid's frame (`light_grid_fit.wgsl`).
@group(0) @binding(5) var<storage, read> ray_angles: array<vec2<f32>>;
// Per ray (in the order of `ray_pixels`): its tile and its rank among the tile's rays.
@group(0) @binding(6) var<storage, read_write> ray_tiles: array<u32>;
@group(0) @binding(7) var<storage, read_write> ray_ranks: array<u32>;
// Per tile: its rays (counted by `map_rays`), its chunks, and the exclusive scans of both.
@group(0) @binding(8) var<storage, read_write> tile_counts: array<atomic<u32>>;
@group(0) @binding(9) var<storage, read_write> tile_chunks: array<u32>;
@group(0) @binding(10) var<storage, read> tile_starts: array<u32>;
@group(0) @binding(11) var<storage, read> tile_chunk_starts: array<u32>;
// Per sorted ray: its tile and its pixel; per chunk, its first sorted ray.
@group(0) @binding(12) var<storage, read_write> tile_keys: array<u32>;
@group(0) @binding(13) var<storage, read_write> tile_rays: array<u32>;
@group(0) @binding(14) var<storage, read_write> chunk_starts: array<u32>;
@group(0) @binding(15) var<storage, read> cell_ranges: array<vec2<u32>>;
@group(0) @binding(16) var<storage, read_write> trace_info: array<atomic<u32>>;
@group(0) @binding(18) var<storage, read_write> dispatch_args: array<u32>;

@compute @workgroup_size(1)
fn begin_reorder() {
    atomicStore(&trace_info[INFO_LARGEST_TILE], 0u);
}

// The tile of a light-grid coordinate, clamped to the grid.
fn tile_of(position: f32, tile_count: u32) -> u32 {
    return min(u32(floor(max(position, 0.0) / f32(config.tile_size))), tile_count - 1u);
}

@compute @workgroup_size(GROUP_SIZE)
fn clear_tiles(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let tile = global_index(lid, wid, nwg);
    if tile < config.tiles_x * config.tiles_y {
        atomicStore(&tile_counts[tile], 0u);
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn map_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let i = global_index(lid, wid, nwg);
    if i >= ray_count[0] {
        return;
    }
    // Every point of the ray lies in this direction from the light.
    let angles = ray_angles[i];
    let tile_x = tile_of(x_of_azimuth(camera, angles.x), config.tiles_x);
    let tile_y = tile_of(y_of_elevation(camera, angles.y), config.tiles_y);
    let tile = tile_y * config.tiles_x + tile_x;
    ray_tiles[i] = tile;
    ray_ranks[i] = atomicAdd(&tile_counts[tile], 1u);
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
fn count_chunks(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let tile = global_index(lid, wid, nwg);
    if tile >= config.tiles_x * config.tiles_y {
        return;
    }
    let rays_in_tile = atomicLoad(&tile_counts[tile]);
    tile_chunks[tile] = div_ceil(rays_in_tile, CHUNK);
    if rays_in_tile != 0u {
        atomicMax(&trace_info[INFO_LARGEST_TILE], tile_pairs(tile));
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn scatter_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = global_index(lid, wid, nwg);
    if i >= ray_count[0] {
        return;
    }
    let tile = ray_tiles[i];
    let rank = ray_ranks[i];
    let sorted = tile_starts[tile] + rank;
    tile_keys[sorted] = tile;
    tile_rays[sorted] = ray_pixels[i];
    if rank % CHUNK == 0u {
        chunk_starts[tile_chunk_starts[tile] + rank / CHUNK] = sorted;
    }
}

// Every chunk gets as many workgroups as the largest tile has triangle ranges (the z
// dimension); a workgroup past its own tile's triangles returns at once.
@compute @workgroup_size(1)
fn prepare_trace() {
    let last = config.tiles_x * config.tiles_y - 1u;
    let chunks = tile_chunk_starts[last] + tile_chunks[last];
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
