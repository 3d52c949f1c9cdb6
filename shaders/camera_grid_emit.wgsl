// Camera grid build, emission (CPU model: `stages::emit_pairs`): `emit_pairs`, one invocation
// per triangle, takes the tiles and nearest depth binning wrote (`spans`) and writes the
// pairs of its first chunk of `config.chunk_tiles` tiles from its offset in the scanned pair
// counts on; `emit_rest_pairs`, one invocation per chunk a larger triangle listed
// (`camera_grid_bin.wgsl`), writes that chunk's. A triangle's pairs come out in tile row,
// tile column order, one per tile in its first slice, as on the CPU. Each pair also takes its
// rank in its cell from the cell's counter (the counting sort's histogram,
// `camera_grid_cells.wgsl`): ranks follow scheduling, so a cell's triangles are placed in no
// fixed order, and every consumer's result must not depend on it.

#import "shared/dispatch.wgsl"
#import "shared/camera_grid.wgsl"
#import "shared/slices.wgsl"

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<storage, read> triangle_len: array<u32>;
@group(0) @binding(2) var<storage, read> pair_len: array<u32>;
@group(0) @binding(3) var<storage, read> pair_offsets: array<u32>;
// Per binned triangle: its tiles and nearest depth (`bin_triangles`).
@group(0) @binding(4) var<storage, read> spans: array<BinnedSpanWords>;
@group(0) @binding(5) var<storage, read_write> emitted_keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> emitted_triangles: array<u32>;
// Per pair: its place among its cell's pairs.
@group(0) @binding(7) var<storage, read_write> emitted_ranks: array<u32>;
// Per cell key: pairs so far (cleared by `clear_cells`).
@group(0) @binding(8) var<storage, read_write> cell_counts: array<atomic<u32>>;
// Per triangle: its pairs (0: culled).
@group(0) @binding(9) var<storage, read> pair_counts: array<u32>;
@group(0) @binding(11) var<storage, read> slice_bounds: SliceBounds;
@group(0) @binding(12) var<storage, read> slice_boundaries: array<f32>;
// Word 0: chunks listed this frame (0 after an overflow).
@group(0) @binding(13) var<storage, read> rest_len: array<u32>;
@group(0) @binding(14) var<storage, read> rest_chunks: array<vec2<u32>>;

// Emits tiles [tiles.x, tiles.y) (row-major in its tile rectangle) of `triangle`'s span, all
// in the slice of its nearest depth, stepping the tile column and row: one division a chunk,
// not one a tile.
fn emit_tiles(triangle: u32, span: GpuBinnedSpan, tiles: vec2<u32>) {
    let first = pair_offsets[triangle];
    let slice = slice_of(span.depth_min);
    let columns = span.tile_x1 - span.tile_x0 + 1u;
    var tile_x = span.tile_x0 + tiles.x % columns;
    var tile_y = span.tile_y0 + tiles.x / columns;
    for (var tile = tiles.x; tile < tiles.y; tile++) {
        let key = cell_key(config, tile_x, tile_y, slice);
        let pair = first + tile;
        emitted_keys[pair] = key;
        emitted_triangles[pair] = triangle;
        emitted_ranks[pair] = atomicAdd(&cell_counts[key], 1u);
        if tile_x == span.tile_x1 {
            tile_x = span.tile_x0;
            tile_y += 1u;
        } else {
            tile_x += 1u;
        }
    }
}

// Nothing in a frame whose pairs overflowed: its grid is empty.
@compute @workgroup_size(GROUP_SIZE)
fn emit_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let triangle = global_index(lid, wid, nwg);
    if triangle >= triangle_len[0] || pair_len[0] == 0u {
        return;
    }
    let count = pair_counts[triangle];
    if count == 0u {
        return;
    }
    emit_tiles(triangle, binned_span_from_words(spans[triangle]), chunk_tiles(config, count, 0u));
}

@compute @workgroup_size(GROUP_SIZE)
fn emit_rest_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let entry = global_index(lid, wid, nwg);
    if entry >= rest_len[0] {
        return;
    }
    let chunk = rest_chunks[entry];
    let triangle = chunk.x;
    emit_tiles(triangle, binned_span_from_words(spans[triangle]), chunk_tiles(config, pair_counts[triangle], chunk.y));
}
