// Which faces of a triangle rays may hit: from its flags (`TRIANGLE_DOUBLE_SIDED`), or, where
// the CPU knows every valid triangle of the scene to be alike, from `TRIANGLE_SIDES` set per
// pipeline (`Sidedness` in `src/camera_grid/gpu.rs`): then the tracers load no flags (on
// lavapipe a load costs a loop over the SIMD lanes, once per triangle test) and leave out the
// face test they never take. Importers declare `triangle_flags`.

#import "shared/intersect.wgsl"

// `Sidedness`: each triangle's flags decide, every triangle is double-sided, none is.
const SIDES_MIXED: u32 = 0u;
const SIDES_DOUBLE: u32 = 1u;
const SIDES_SINGLE: u32 = 2u;
override TRIANGLE_SIDES: u32 = SIDES_MIXED;

// Whether a triangle of these flags is hit from the front only.
fn flags_single_sided(flags: u32) -> bool {
    if TRIANGLE_SIDES == SIDES_DOUBLE {
        return false;
    }
    if TRIANGLE_SIDES == SIDES_SINGLE {
        return true;
    }
    return (flags & TRIANGLE_DOUBLE_SIDED) == 0u;
}

// Whether valid triangle `t` is hit from the front only (its flags are loaded only when the
// scene mixes both kinds).
fn single_sided(t: u32) -> bool {
    if TRIANGLE_SIDES == SIDES_MIXED {
        return (triangle_flags[t] & TRIANGLE_DOUBLE_SIDED) == 0u;
    }
    return flags_single_sided(0u);
}
