// Camera grid build, per-triangle stages (CPU model: `camera_grid::CameraGrid::build`):
// `begin_frame` checks the triangle count and resets the frame's counters, `bin_triangles`
// culls, clips and bounds each triangle, writes a binned one's tiles and nearest depth
// (`spans`), counts its pairs (one per tile it covers: no slice is needed for that) and
// reduces the depth extent, the binned count and the pair total in registers over
// `BIN_TRIANGLES` triangles before its atomics, `finish_depth_extent` turns the
// extent into the slice layout (adaptive slices: then `histogram_depths` and `place_slices`
// place the boundaries) and checks the pair total against capacity. A triangle covering more
// than `config.chunk_tiles` tiles lists its further chunks of that many tiles in
// `rest_chunks`, so that the emission (`camera_grid_emit.wgsl`) gives each chunk its own
// invocation and none loops over a scene-sized range.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"
#import "shared/cell_span.wgsl"
#import "shared/slices.wgsl"
#import "shared/triangle_corners.wgsl"
#import "shared/triangle_sides.wgsl"

// Back-face margin of the CPU model (`camera_grid` module docs).
const BACK_FACE_MARGIN: f32 = 1e-4;

// The projection kind `bin_triangles` bins (`PROJECTION_PINHOLE`, `PROJECTION_SPHERICAL`),
// or `PROJECTION_ANY`. A pipeline for one kind leaves the other kind's footprint out: on
// lavapipe the untaken spherical code still cost 2-4 ms a pinhole build (BENCHMARKS.md).
override BINNED_PROJECTION: u32 = PROJECTION_ANY;

// `build_atomics` holds REDUCTION_SLOTS slots of these words, one 64-byte line each; workgroup
// w adds into slot w % REDUCTION_SLOTS, and the one-invocation kernels after the pass reduce
// the slots. Every triangle adding to the same few words made those atomics contend: without
// the spread they cost more than the binning and counting themselves (BENCHMARKS.md).
const DEPTH_MIN_BITS: u32 = 0u;
const DEPTH_MAX_BITS: u32 = 1u;
const PAIR_TOTAL: u32 = 2u;
const PAIR_TOTAL_WRAPPED: u32 = 3u;
const BINNED_TRIANGLES: u32 = 4u;
// Slot 0 only: entries of `rest_chunks` so far.
const REST_CHUNKS: u32 = 5u;
const REDUCTION_SLOTS: u32 = 64u;
const SLOT_WORDS: u32 = 16u;

// Triangles one `bin_triangles` invocation bins, striped (triangle `base + j * GROUP_SIZE +
// lid`), whose reductions meet in registers: one set of atomics per invocation, not per
// triangle (the atomics cost more than the binning, BENCHMARKS.md).
const BIN_TRIANGLES: u32 = 8u;

fn slot_word(group: u32, word: u32) -> u32 {
    return (group % REDUCTION_SLOTS) * SLOT_WORDS + word;
}

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> config: GridConfig;
@group(0) @binding(2) var<storage, read> triangle_count: array<u32>;
@group(0) @binding(3) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(17) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> triangle_flags: array<u32>;
// Word 0: the frame's triangle count once checked against capacity (the scan's length).
@group(0) @binding(5) var<storage, read_write> triangle_len: array<u32>;
@group(0) @binding(6) var<storage, read_write> build_atomics: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read_write> overflow: array<u32>;
@group(0) @binding(8) var<storage, read_write> counters: array<atomic<u32>>;
@group(0) @binding(9) var<storage, read_write> dispatch_args: array<u32>;
// Per binned triangle (pair count > 0): what the histogram and the emission read of it.
@group(0) @binding(10) var<storage, read_write> spans: array<BinnedSpanWords>;
@group(0) @binding(11) var<storage, read_write> slice_bounds: SliceBounds;
@group(0) @binding(13) var<storage, read_write> pair_counts: array<u32>;
// Word 0: pairs to emit, sort and scan for cell ranges (0 after an overflow).
@group(0) @binding(14) var<storage, read_write> pair_len: array<u32>;
// Adaptive slices: the depth histogram (`DEPTH_BINS` words) and the `slices + 1` boundaries.
@group(0) @binding(15) var<storage, read_write> depth_histogram: array<atomic<u32>>;
@group(0) @binding(16) var<storage, read_write> slice_boundaries: array<f32>;
// (triangle, chunk) of every chunk of `config.chunk_tiles` tiles after a triangle's first,
// in no fixed order; `rest_chunk_capacity()` entries.
@group(0) @binding(19) var<storage, read_write> rest_chunks: array<vec2<u32>>;
// Word 0: entries of `rest_chunks` this frame (0 after an overflow).
@group(0) @binding(20) var<storage, read_write> rest_len: array<u32>;
// `LISTED_*` words: tiles and groups listed so far (`camera_grid_cells.wgsl`,
// `camera_grid_work_items.wgsl`).
@group(0) @binding(22) var<storage, read_write> tile_list_lens: array<u32>;
// Word 0: pairs the stable sort sorts, 0 until `finish_cells` finds a crowded tile.
@group(0) @binding(21) var<storage, read_write> stable_sort: array<u32>;

fn write_dispatch(offset: u32, workgroups: u32) {
    let args = fold_dispatch(workgroups);
    dispatch_args[offset] = args.x;
    dispatch_args[offset + 1u] = args.y;
    dispatch_args[offset + 2u] = args.z;
}

@compute @workgroup_size(1)
fn begin_frame() {
    var n = triangle_count[0];
    overflow[OVERFLOW_PAIRS] = 0u;
    overflow[OVERFLOW_TRIANGLES] = 0u;
    overflow[OVERFLOW_UNSORTED] = 0u;
    if n > config.triangle_capacity {
        overflow[OVERFLOW_TRIANGLES] = n;
        n = 0u;
    }
    triangle_len[0] = n;
    for (var slot = 0u; slot < REDUCTION_SLOTS; slot++) {
        atomicStore(&build_atomics[slot_word(slot, DEPTH_MIN_BITS)], bitcast<u32>(f32_infinity()));
        atomicStore(&build_atomics[slot_word(slot, DEPTH_MAX_BITS)], 0u);
        atomicStore(&build_atomics[slot_word(slot, PAIR_TOTAL)], 0u);
        atomicStore(&build_atomics[slot_word(slot, PAIR_TOTAL_WRAPPED)], 0u);
        atomicStore(&build_atomics[slot_word(slot, BINNED_TRIANGLES)], 0u);
    }
    atomicStore(&build_atomics[slot_word(0u, REST_CHUNKS)], 0u);
    for (var i = 0u; i < 4u; i++) {
        atomicStore(&counters[i], 0u);
    }
    tile_list_lens[LISTED_OCCUPIED_TILES] = 0u;
    tile_list_lens[LISTED_EMPTY_TILES] = 0u;
    tile_list_lens[LISTED_OCCUPIED_GROUPS] = 0u;
    write_dispatch(DISPATCH_PER_TRIANGLE, div_ceil(n, GROUP_SIZE));
    write_dispatch(DISPATCH_BIN, div_ceil(n, GROUP_SIZE * BIN_TRIANGLES));
}

// Entries `rest_chunks` holds: a frame whose pairs fit the pair capacity never needs more (a
// triangle of c > chunk tiles lists ceil(c / chunk) - 1 < c / chunk chunks).
fn rest_chunk_capacity() -> u32 {
    return config.pair_capacity / config.chunk_tiles + 1u;
}

// The footprint under `BINNED_PROJECTION`; a camera of another kind bins nothing (the grid
// compiles the pipeline for the kind it is given, `GpuCameraGrid::set_projection_kind`).
fn binned_footprint(v: array<vec3<f32>, 3>) -> GpuFootprint {
    if BINNED_PROJECTION == PROJECTION_ANY {
        return projection_footprint(camera, v, config.near_clip);
    }
    var f: GpuFootprint;
    if BINNED_PROJECTION == PROJECTION_PINHOLE {
        f = pinhole_footprint(camera, v, config.near_clip);
    } else {
        f = spherical_footprint(camera, v, config.near_clip);
    }
    // A select, not a branch: see `tests/common/uniform_branches.rs`.
    f.binned = select(0u, f.binned, camera.projection_kind == BINNED_PROJECTION);
    return f;
}

// `bin_triangle` of the CPU model: the footprint, or binned = 0 if the triangle is never hit,
// a clear back face of a single-sided triangle, behind the near clip or off screen.
fn bin_triangle(id: u32) -> GpuFootprint {
    let none = empty_footprint();
    let flags = triangle_flags[id];
    if (flags & TRIANGLE_VALID) == 0u {
        return none;
    }
    let v = array<vec3<f32>, 3>(triangle_corner(id, 0u).xyz, triangle_corner(id, 1u).xyz, triangle_corner(id, 2u).xyz);
    if flags_single_sided(flags) {
        let eye = camera.eye;
        let n = cross3(v[1] - v[0], v[2] - v[0]);
        let farthest_squared = max(
            max(max(0.0, dot3(v[0] - eye, v[0] - eye)), dot3(v[1] - eye, v[1] - eye)),
            dot3(v[2] - eye, v[2] - eye),
        );
        if dot3(n, v[0] - eye) > BACK_FACE_MARGIN * sqrt(dot3(n, n)) * sqrt(farthest_squared) {
            return none;
        }
    }
    let f = binned_footprint(v);
    if f.binned == 0u {
        return none;
    }
    let well_formed = f.x_min <= f.x_max && f.y_min <= f.y_max && f.depth_min <= f.depth_max
        && f.depth_max >= config.near_clip;
    let width = f32(camera.width);
    let height = f32(camera.height);
    let on_screen = f.x_max >= 0.0 && f.x_min <= width && f.y_max >= 0.0 && f.y_min <= height;
    if !(well_formed && on_screen) {
        return none;
    }
    return f;
}

@compute @workgroup_size(GROUP_SIZE)
fn bin_triangles(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = config.contraction_guard;
    let group = linear_workgroup_id(wid, nwg);
    let n = triangle_len[0];
    let base = group * (GROUP_SIZE * BIN_TRIANGLES) + lid;
    var min_bits = bitcast<u32>(f32_infinity());
    var max_bits = 0u;
    var binned = 0u;
    var total = 0u;
    var wrapped = false;
    // Chunks after the first (at most 256 per triangle).
    var rest = 0u;
    for (var j = 0u; j < BIN_TRIANGLES; j++) {
        let id = base + j * GROUP_SIZE;
        if id >= n {
            break;
        }
        let f = bin_triangle(id);
        var count = 0u;
        if f.binned != 0u {
            let tiles = binned_tiles(f);
            spans[id] = binned_span_words(tiles.span);
            // Padded depths are positive (depth_min >= near_clip > 0), and positive floats
            // order like their bit patterns.
            min_bits = min(min_bits, bitcast<u32>(tiles.span.depth_min));
            max_bits = max(max_bits, bitcast<u32>(padded_depth_max(f)));
            // One pair per tile, in the first slice (`stages::emit_pairs`).
            count = tiles.count;
            binned += 1u;
            // A wrapping add means the true total is at least 2^32: the pair indices would
            // not fit.
            wrapped = wrapped || total + count < total;
            total += count;
            rest += div_ceil(count, config.chunk_tiles) - 1u;
        }
        pair_counts[id] = count;
    }
    if binned == 0u {
        return;
    }
    atomicMin(&build_atomics[slot_word(group, DEPTH_MIN_BITS)], min_bits);
    atomicMax(&build_atomics[slot_word(group, DEPTH_MAX_BITS)], max_bits);
    atomicAdd(&build_atomics[slot_word(group, BINNED_TRIANGLES)], binned);
    let before = atomicAdd(&build_atomics[slot_word(group, PAIR_TOTAL)], total);
    if wrapped || before + total < before {
        atomicStore(&build_atomics[slot_word(group, PAIR_TOTAL_WRAPPED)], 1u);
    }
    if rest == 0u {
        return;
    }
    // Entries past the capacity are dropped: the frame's pairs then overflow too, and it is
    // redone with both grown.
    var entry = atomicAdd(&build_atomics[slot_word(0u, REST_CHUNKS)], rest);
    let capacity = rest_chunk_capacity();
    for (var j = 0u; j < BIN_TRIANGLES; j++) {
        let id = base + j * GROUP_SIZE;
        if id >= n {
            break;
        }
        // Written by this invocation above.
        let chunks = div_ceil(pair_counts[id], config.chunk_tiles);
        for (var chunk = 1u; chunk < chunks; chunk++) {
            if entry < capacity {
                rest_chunks[entry] = vec2<u32>(id, chunk);
            }
            entry += 1u;
        }
    }
}

// `depth_extent` + `SliceLayout::new`: near clamped to near_clip; the scale is computed once
// here, so binning and tracing slice with the same value. Adaptive slices: the histogram's
// bin step, and the histogram cleared for `histogram_depths`. Then the pair total against
// capacity (recorded in `overflow`, then nothing is emitted), the per-chunk and per-pair
// dispatch sizes, and no stable sort yet.
@compute @workgroup_size(1)
fn finish_depth_extent() {
    if config.spacing == SPACING_ADAPTIVE {
        for (var bin = 0u; bin < DEPTH_BINS; bin++) {
            atomicStore(&depth_histogram[bin], 0u);
        }
    }
    var min_bits = bitcast<u32>(f32_infinity());
    var max_bits = 0u;
    var total = 0u;
    var wrapped = false;
    var binned = 0u;
    for (var slot = 0u; slot < REDUCTION_SLOTS; slot++) {
        min_bits = min(min_bits, atomicLoad(&build_atomics[slot_word(slot, DEPTH_MIN_BITS)]));
        max_bits = max(max_bits, atomicLoad(&build_atomics[slot_word(slot, DEPTH_MAX_BITS)]));
        let part = atomicLoad(&build_atomics[slot_word(slot, PAIR_TOTAL)]);
        wrapped = wrapped || total + part < total
            || atomicLoad(&build_atomics[slot_word(slot, PAIR_TOTAL_WRAPPED)]) != 0u;
        total += part;
        binned += atomicLoad(&build_atomics[slot_word(slot, BINNED_TRIANGLES)]);
    }
    atomicStore(&counters[COUNTER_BINNED_TRIANGLES], binned);
    if wrapped {
        overflow[OVERFLOW_PAIRS] = 0xffffffffu;
        total = 0u;
    } else if total > config.pair_capacity {
        overflow[OVERFLOW_PAIRS] = total;
        total = 0u;
    }
    pair_len[0] = total;
    write_dispatch(DISPATCH_PER_PAIR, div_ceil(total, GROUP_SIZE));
    stable_sort[0] = 0u;
    atomicStore(&counters[COUNTER_PAIRS], total);
    // Within capacity whenever the pairs are (`rest_chunk_capacity`).
    let rest = select(0u, atomicLoad(&build_atomics[slot_word(0u, REST_CHUNKS)]), total > 0u);
    rest_len[0] = rest;
    write_dispatch(DISPATCH_REST_CHUNKS, div_ceil(rest, GROUP_SIZE));
    if max_bits == 0u {
        slice_bounds = SliceBounds(0.0, 0.0, 0.0, 0u, 0u, 0u, 0u, 0u);
        return;
    }
    let near = max(bitcast<f32>(min_bits), config.near_clip);
    let far = bitcast<f32>(max_bits);
    var scale = 0.0;
    var step = 0u;
    if config.spacing == SPACING_UNIFORM {
        scale = f32(config.slices) / (far - near);
    } else if config.spacing == SPACING_ADAPTIVE {
        // `depth_bin_step`.
        let range = bitcast<u32>(far) - bitcast<u32>(near);
        step = max(range / DEPTH_BINS + select(0u, 1u, range % DEPTH_BINS != 0u), 1u);
    } else {
        scale = f32(config.slices) / log(far / near);
    }
    slice_bounds = SliceBounds(near, far, scale, 1u, step, 0u, 0u, 0u);
}

// Adaptive slices, `depth_histogram` of the CPU model: each binned triangle adds its pair
// count (tiles covered) to the bin of its padded nearest depth. Atomic adds commute, so the
// histogram is the same whatever the order.
@compute @workgroup_size(GROUP_SIZE)
fn histogram_depths(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let id = global_index(lid, wid, nwg);
    if id >= triangle_len[0] {
        return;
    }
    // Binned triangles cover at least one tile; the others count 0.
    let pairs = pair_counts[id];
    if pairs == 0u {
        return;
    }
    let bin = depth_bin(binned_span_from_words(spans[id]).depth_min, slice_bounds.near, slice_bounds.depth_bin_step);
    atomicAdd(&depth_histogram[bin], pairs);
}

// Adaptive slices, `adaptive_boundaries` of the CPU model: bins front to back into the
// current slice until it holds its share of what is left, then the next bin edge closes it.
// One invocation, DEPTH_BINS + slices + 1 loop steps (at most 2049 for 1024 slices).
@compute @workgroup_size(1)
fn place_slices() {
    let bounds = slice_bounds;
    if bounds.visible == 0u {
        return;
    }
    let slices = config.slices;
    let near_bits = bitcast<u32>(bounds.near);
    let far_bits = bitcast<u32>(bounds.far);
    var remaining = 0u;
    for (var bin = 0u; bin < DEPTH_BINS; bin++) {
        remaining += atomicLoad(&depth_histogram[bin]);
    }
    slice_boundaries[0] = bounds.near;
    for (var k = 1u; k <= slices; k++) {
        slice_boundaries[k] = bounds.far;
    }
    var taken = 0u;
    var closed = 0u;
    for (var bin = 0u; bin + 1u < DEPTH_BINS; bin++) {
        taken += atomicLoad(&depth_histogram[bin]);
        let left = slices - closed;
        let share = remaining / left + select(0u, 1u, remaining % left != 0u);
        if closed + 1u < slices && taken > 0u && taken >= share {
            closed += 1u;
            slice_boundaries[closed] = bitcast<f32>(min(near_bits + (bin + 1u) * bounds.depth_bin_step, far_bits));
            remaining -= taken;
            taken = 0u;
        }
    }
}
