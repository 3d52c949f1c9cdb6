// The frame's depth slicing (`SliceLayout`), read from the importer's bindings
// `slice_bounds: SliceBounds` and `slice_boundaries: array<f32>` (adaptive slices: the
// `slices + 1` depths where slices start) and its `config: GridConfig`. Binning, the
// camera-grid trace and the shadow trace all slice through these functions.

#import "shared/camera_grid.wgsl"

// `camera_grid::DEPTH_BINS`: bins of the adaptive slices' depth histogram.
const DEPTH_BINS: u32 = 1024u;

// `camera_grid::depth_bin`: the histogram bin of `depth`, even in the f32 bit pattern above
// `near` (bin 0 at or below it, and for NaN), clamped to the last bin.
fn depth_bin(depth: f32, near: f32, step: u32) -> u32 {
    if !(depth > near) {
        return 0u;
    }
    return min((bitcast<u32>(depth) - bitcast<u32>(near)) / step, DEPTH_BINS - 1u);
}

// The kernel's slice spacing (`SPACING_*`, `camera_grid::gpu::spacing_constant`) where its
// pipeline compiles it in, else SPACING_FROM_CONFIG: `config.spacing`. llvmpipe runs every
// spacing's code under lane masks when the spacing is known only at run time.
const SPACING_FROM_CONFIG: u32 = 0xffffffffu;
override SLICE_SPACING: u32 = SPACING_FROM_CONFIG;

fn slice_spacing() -> u32 {
    return select(SLICE_SPACING, config.spacing, SLICE_SPACING == SPACING_FROM_CONFIG);
}

// `SliceLayout::slice_of`: the slice holding `depth`, clamped to [0, slices - 1]. Adaptive:
// the inner boundaries at or below depth, by binary search (at most 11 steps for the 1024
// slices the command line allows).
fn slice_of(depth: f32) -> u32 {
    let bounds = slice_bounds;
    var position: f32;
    if slice_spacing() == SPACING_ADAPTIVE {
        // The first inner boundary above depth is in [lo, hi] (hi = slices: none is).
        var lo = 1u;
        var hi = config.slices;
        while lo < hi {
            let mid = lo + (hi - lo) / 2u;
            if slice_boundaries[mid] <= depth {
                lo = mid + 1u;
            } else {
                hi = mid;
            }
        }
        return lo - 1u;
    } else if slice_spacing() == SPACING_UNIFORM {
        position = (depth - bounds.near) * bounds.scale;
    } else {
        position = log(depth / bounds.near) * bounds.scale;
    }
    let last = f32(config.slices - 1u);
    if position > 0.0 {
        return u32(floor(min(position, last)));
    }
    return 0u;
}

// `slice_of(depth) <= slice`, the trace's finality test. Adaptive: the next slice's start
// lies above depth (boundaries do not decrease), with no search.
fn slice_ends_at_or_before(depth: f32, slice: u32) -> bool {
    if slice_spacing() == SPACING_ADAPTIVE {
        return slice + 1u >= config.slices || !(slice_boundaries[slice + 1u] <= depth);
    }
    return slice_of(depth) <= slice;
}
