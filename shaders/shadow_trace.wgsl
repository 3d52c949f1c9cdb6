// Shadow trace over a light grid (CPU model: `reference::shadow::light_visible`): one
// workgroup per chunk of at most r rays of one light-grid tile (`shadow_reorder.wgsl`) and
// per range of at most TRIANGLE_RANGE of that tile's triangles, so no invocation loops more
// than about TRIANGLE_RANGE + TRIANGLE_RANGE / BATCH times (lavapipe's 65535-iteration limit)
// however crowded a cell is. The workgroup loads its range's triangles, from the tile's cells
// up to the slice of its farthest ray, into workgroup memory in batches; each ray tests them
// until one occludes it, and the workgroup stops when all its rays are occluded. A hit clears
// the light's bit in the pixel's shadow-mask word (atomicAnd: any-hit is order-independent,
// so workgroups of one chunk combine deterministically). `finish_light` records the light's
// counters and folds the light grid's overflow words into the frame's.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"
#import "shared/slices.wgsl"
#import "shared/shadow_ray.wgsl"
#import "shared/shadow_trace_info.wgsl"
#import "shared/triangle_corners.wgsl"
#import "shared/triangle_sides.wgsl"

override CHUNK: u32 = 64u;
const BATCH: u32 = 64u;

// Words of `light_stats`: the frame's light-grid overflow, then one row per light.
const STATS_OVERFLOW: u32 = 0u;
const STATS_ROW_START: u32 = 2u;
const STATS_ROW: u32 = 4u;

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<uniform> params: ShadowParams;
@group(0) @binding(2) var<storage, read> slice_bounds: SliceBounds;
@group(0) @binding(3) var<storage, read> cell_ranges: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> pair_triangles: array<u32>;
@group(0) @binding(5) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(17) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(7) var<storage, read> rays: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> tile_keys: array<u32>;
@group(0) @binding(9) var<storage, read> tile_rays: array<u32>;
@group(0) @binding(10) var<storage, read> chunk_starts: array<u32>;
@group(0) @binding(11) var<storage, read> trace_info: array<u32>;
@group(0) @binding(12) var<storage, read_write> shadow_mask: array<atomic<u32>>;
@group(0) @binding(13) var<storage, read> grid_counters: array<u32>;
@group(0) @binding(14) var<storage, read> grid_overflow: array<u32>;
@group(0) @binding(15) var<storage, read_write> light_stats: array<u32>;
// The light grid's adaptive slice boundaries, if any (`shared/slices.wgsl`).
@group(0) @binding(16) var<storage, read> slice_boundaries: array<f32>;

var<workgroup> batch_p0: array<vec4<f32>, BATCH>;
var<workgroup> batch_p1: array<vec4<f32>, BATCH>;
var<workgroup> batch_p2: array<vec4<f32>, BATCH>;
// Only where the scene mixes both kinds (`TRIANGLE_SIDES`).
var<workgroup> batch_single_sided: array<u32, BATCH>;
// Rays of the workgroup not yet occluded, and a copy for uniform reads.
var<workgroup> pending: atomic<u32>;
var<workgroup> pending_snapshot: u32;
// Bits of the farthest ray origin's distance from the light (positive floats order like
// their bits).
var<workgroup> farthest_bits: atomic<u32>;
// This workgroup's [start, end) in the sorted pairs.
var<workgroup> pair_span: vec2<u32>;

// Whether the staged batch's triangle `j` is hit from the front only.
fn batch_single_sided_at(j: u32) -> bool {
    if TRIANGLE_SIDES == SIDES_MIXED {
        return batch_single_sided[j] != 0u;
    }
    return flags_single_sided(0u);
}

// The tile's pairs in slices 0..=last: its cells are consecutive keys, so one run.
fn tile_span(tile: u32, last: u32) -> vec2<u32> {
    var lo = 0xffffffffu;
    var hi = 0u;
    for (var s = 0u; s <= last; s++) {
        let range = cell_ranges[tile * config.slices + s];
        if range.y > range.x {
            lo = min(lo, range.x);
            hi = max(hi, range.y);
        }
    }
    return select(vec2<u32>(0u, 0u), vec2<u32>(lo, hi), hi > lo);
}

// Rays each invocation of `trace_shadows_direct` tests a triangle against. On lavapipe a
// storage load at per-lane addresses is a loop over the lanes for every component, and a
// triangle's pair, flags and corners cost more than a ray's test of it, so four rays share
// one load of each triangle (traces 1.25-1.7x faster than with one ray; eight: no faster).
const RAYS_PER_INVOCATION: u32 = 4u;

// One ray of a direct-trace invocation: its pixel, its ray and its part of the tile's pairs,
// [start, stop) (start = NO_PAIR, stop = 0 when it has none).
struct ChunkRay {
    pixel: u32,
    ray: WatertightRay,
    start: u32,
    stop: u32,
}

const NO_PAIR: u32 = 0xffffffffu;

// Sorted ray `i` of the chunk ending at `end` (none past it), in `tile`, for triangle range
// `part`.
fn chunk_ray(i: u32, end: u32, tile: u32, part: u32) -> ChunkRay {
    var result = ChunkRay(0u, WatertightRay(vec3<f32>(0.0), vec3<u32>(0u), vec3<f32>(0.0)), NO_PAIR, 0u);
    if i < end {
        let pixel = tile_rays[i];
        let origin = rays[pixel].xyz;
        let to_light = params.light_position - origin;
        let span = tile_span(tile, slice_of(sqrt(dot3(to_light, to_light))));
        let start = span.x + min(part * TRIANGLE_RANGE, span.y - span.x);
        let stop = min(start + TRIANGLE_RANGE, span.y);
        if start < stop {
            result = ChunkRay(pixel, watertight_ray(origin, to_light), start, stop);
        }
    }
    return result;
}

fn in_part(r: ChunkRay, q: u32) -> bool {
    return q >= r.start && q < r.stop;
}

fn clear_if_occluded(r: ChunkRay, occluded: bool) {
    if occluded {
        atomicAnd(&shadow_mask[params.mask_offset + r.pixel], ~params.mask_bit);
    }
}

@compute @workgroup_size(CHUNK)
fn trace_shadows(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let chunk = linear_workgroup_id(wid, nwg);
    let part = wid.z;
    let chunks = trace_info[INFO_CHUNKS];
    if chunk >= chunks || part >= trace_info[INFO_RANGES] {
        return;
    }
    let first = chunk_starts[chunk];
    let end = select(trace_info[INFO_RAYS], chunk_starts[chunk + 1u], chunk + 1u < chunks);
    let i = first + lid;
    let has_ray = i < end;
    var pixel = 0u;
    var origin = vec3<f32>(0.0);
    var to_light = vec3<f32>(0.0);
    if lid == 0u {
        atomicStore(&pending, 0u);
        atomicStore(&farthest_bits, 0u);
    }
    workgroupBarrier();
    if has_ray {
        pixel = tile_rays[i];
        origin = rays[pixel].xyz;
        to_light = params.light_position - origin;
        atomicAdd(&pending, 1u);
        atomicMax(&farthest_bits, bitcast<u32>(sqrt(dot3(to_light, to_light))));
    }
    workgroupBarrier();
    if lid == 0u {
        let bounds = slice_bounds;
        var span = vec2<u32>(0u, 0u);
        if bounds.visible != 0u {
            let last = slice_of(bitcast<f32>(atomicLoad(&farthest_bits)));
            let tile = tile_span(tile_keys[first], last);
            let start = tile.x + min(part * TRIANGLE_RANGE, tile.y - tile.x);
            span = vec2<u32>(start, min(start + TRIANGLE_RANGE, tile.y));
        }
        pair_span = span;
    }
    let span = workgroupUniformLoad(&pair_span);
    var occluded = false;
    for (var batch_start = span.x; batch_start < span.y; batch_start += BATCH) {
        if lid == 0u {
            pending_snapshot = atomicLoad(&pending);
        }
        // Also keeps the previous batch in place until every ray has tested it. A stale
        // count only delays stopping by a batch.
        if workgroupUniformLoad(&pending_snapshot) == 0u {
            break;
        }
        let batch_end = min(batch_start + BATCH, span.y);
        for (var j = lid; j < BATCH; j += CHUNK) {
            if batch_start + j < batch_end {
                let triangle = pair_triangles[batch_start + j];
                batch_p0[j] = triangle_corner(triangle, 0u);
                batch_p1[j] = triangle_corner(triangle, 1u);
                batch_p2[j] = triangle_corner(triangle, 2u);
                if TRIANGLE_SIDES == SIDES_MIXED {
                    batch_single_sided[j] = select(0u, 1u, single_sided(triangle));
                }
            }
        }
        workgroupBarrier();
        if has_ray && !occluded {
            let ray = watertight_ray(origin, to_light);
            for (var j = 0u; j < batch_end - batch_start; j++) {
                if shadow_hit(ray, batch_p0[j].xyz, batch_p1[j].xyz, batch_p2[j].xyz, batch_single_sided_at(j)) {
                    occluded = true;
                    atomicSub(&pending, 1u);
                    break;
                }
            }
        }
    }
    if occluded {
        atomicAnd(&shadow_mask[params.mask_offset + pixel], ~params.mask_bit);
    }
}

// The direct variant (`TraceVariant::Direct`): the same dispatch, but with no workgroup
// memory and no barrier: every invocation walks the tile's triangles straight from storage
// for RAYS_PER_INVOCATION consecutive rays of the chunk at once, each ray up to the slice of
// its own origin (a triangle listed in a later slice starts beyond it) and until its first
// occluder, so it tests a subset of what `trace_shadows` gives it. Every ray's part starts at
// the same pair (the tile's first non-empty cell, plus the part's offset), so the rays of an
// invocation walk one run of at most TRIANGLE_RANGE pairs, and every occluder is in one of a
// ray's parts. Same mask bits.
@compute @workgroup_size((CHUNK + RAYS_PER_INVOCATION - 1u) / RAYS_PER_INVOCATION)
fn trace_shadows_direct(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let chunk = linear_workgroup_id(wid, nwg);
    let part = wid.z;
    let chunks = trace_info[INFO_CHUNKS];
    if chunk >= chunks || part >= trace_info[INFO_RANGES] {
        return;
    }
    let bounds = slice_bounds;
    if bounds.visible == 0u {
        return;
    }
    let first = chunk_starts[chunk];
    let end = select(trace_info[INFO_RAYS], chunk_starts[chunk + 1u], chunk + 1u < chunks);
    let tile = tile_keys[first];
    // Written out: the same four rays as arrays walked by loops measured slower on lavapipe
    // than two rays written out.
    let i = first + RAYS_PER_INVOCATION * lid;
    let a = chunk_ray(i, end, tile, part);
    let b = chunk_ray(i + 1u, end, tile, part);
    let c = chunk_ray(i + 2u, end, tile, part);
    let d = chunk_ray(i + 3u, end, tile, part);
    var occluded = vec4<bool>(false);
    let start = min(min(a.start, b.start), min(c.start, d.start));
    let stop = max(max(a.stop, b.stop), max(c.stop, d.stop));
    for (var q = start; q < stop; q++) {
        let triangle = pair_triangles[q];
        let one_sided = single_sided(triangle);
        let p0 = triangle_corner(triangle, 0u).xyz;
        let p1 = triangle_corner(triangle, 1u).xyz;
        let p2 = triangle_corner(triangle, 2u).xyz;
        occluded.x = occluded.x || (in_part(a, q) && shadow_hit(a.ray, p0, p1, p2, one_sided));
        occluded.y = occluded.y || (in_part(b, q) && shadow_hit(b.ray, p0, p1, p2, one_sided));
        occluded.z = occluded.z || (in_part(c, q) && shadow_hit(c.ray, p0, p1, p2, one_sided));
        occluded.w = occluded.w || (in_part(d, q) && shadow_hit(d.ray, p0, p1, p2, one_sided));
        let past = vec4<u32>(q + 1u) >= vec4<u32>(a.stop, b.stop, c.stop, d.stop);
        if all(occluded | past) {
            break;
        }
    }
    clear_if_occluded(a, occluded.x);
    clear_if_occluded(b, occluded.y);
    clear_if_occluded(c, occluded.z);
    clear_if_occluded(d, occluded.w);
}

// After the light's trace: its row of counters (shadow rays, light-grid pairs, non-empty
// light-grid cells, chunks launched) and the largest overflow words of the frame's lights.
@compute @workgroup_size(1)
fn finish_light() {
    let row = STATS_ROW_START + params.light_index * STATS_ROW;
    light_stats[row] = trace_info[INFO_RAYS];
    light_stats[row + 1u] = grid_counters[COUNTER_PAIRS];
    light_stats[row + 2u] = grid_counters[COUNTER_NON_EMPTY_CELLS];
    light_stats[row + 3u] = trace_info[INFO_CHUNKS];
    for (var w = 0u; w < 2u; w++) {
        let earlier = select(light_stats[STATS_OVERFLOW + w], 0u, params.light_index == 0u);
        light_stats[STATS_OVERFLOW + w] = max(earlier, grid_overflow[w]);
    }
}
