// A binned footprint's tiles (`camera_grid::cell_span` of the CPU model): those of its padded
// screen rectangle, and its padded depth range. Reads the importer's `config: GridConfig`;
// kernels set `contraction_guard` first.

#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"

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

// The binned span of a footprint (`camera_grid::cell_span` but for the slices and the last
// row) and its tile count, the triangle's pairs.
struct BinnedTiles {
    span: GpuBinnedSpan,
    count: u32,
}

fn binned_tiles(f: GpuFootprint) -> BinnedTiles {
    let tx = tile_range(f.x_min, f.x_max, config.tiles_x);
    let ty = tile_range(f.y_min, f.y_max, config.tiles_y);
    let count = (tx.y - tx.x + 1u) * (ty.y - ty.x + 1u);
    return BinnedTiles(GpuBinnedSpan(tx.x, tx.y, ty.x, padded_depth_min(f)), count);
}
