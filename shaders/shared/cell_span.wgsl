// A binned footprint's cell span (`camera_grid::cell_span` of the CPU model): the tiles of its
// padded screen rectangle and the slices of its padded depth range. Reads the importer's
// `config: GridConfig` (and, through `slice_of`, its slice bindings); kernels set
// `contraction_guard` first.

#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/slices.wgsl"

// Rounding margins of the CPU model (`camera_grid` module docs).
const PIXEL_PAD: f32 = 0.01;
const PIXEL_PAD_RELATIVE: f32 = 1e-5;
const DEPTH_PAD_RELATIVE: f32 = 1e-4;

fn padded_depth_min(f: GpuFootprint) -> f32 {
    return f.depth_min - mul(DEPTH_PAD_RELATIVE, abs(f.depth_min));
}

fn padded_depth_max(f: GpuFootprint) -> f32 {
    return f.depth_max + mul(DEPTH_PAD_RELATIVE, abs(f.depth_max));
}

fn pixel_pad(v: f32) -> f32 {
    return PIXEL_PAD + mul(PIXEL_PAD_RELATIVE, abs(v));
}

// First and last tile of a padded screen interval, clamped in float before converting.
fn tile_range(lo: f32, hi: f32, tile_count: u32) -> vec2<u32> {
    let s = f32(config.tile_size);
    let limit = f32(tile_count) * s;
    let lo_clamped = min(max(lo - pixel_pad(lo), 0.0), limit);
    let hi_clamped = min(max(hi + pixel_pad(hi), 0.0), limit);
    return vec2<u32>(
        min(u32(floor(lo_clamped / s)), tile_count - 1u),
        min(u32(floor(hi_clamped / s)), tile_count - 1u),
    );
}

// Tiles covered (the triangle's pairs, one per tile).
fn footprint_tile_count(f: GpuFootprint) -> u32 {
    let tx = tile_range(f.x_min, f.x_max, config.tiles_x);
    let ty = tile_range(f.y_min, f.y_max, config.tiles_y);
    return (tx.y - tx.x + 1u) * (ty.y - ty.x + 1u);
}

fn cell_span(f: GpuFootprint) -> GpuCellSpan {
    let tx = tile_range(f.x_min, f.x_max, config.tiles_x);
    let ty = tile_range(f.y_min, f.y_max, config.tiles_y);
    return GpuCellSpan(tx.x, tx.y, ty.x, ty.y, slice_of(padded_depth_min(f)), slice_of(padded_depth_max(f)), 0u, 0u);
}
