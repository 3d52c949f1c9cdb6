// f32 as order-preserving u32 keys, so that bounds reduce with atomicMin / atomicMax.
// CPU mirror: `frame_setup::cpu::f32_to_key` / `key_to_f32`.

// Maps f32 to u32 so that unsigned order is float order (negative floats flip all bits).
fn ordered_key(x: f32) -> u32 {
    let bits = bitcast<u32>(x);
    return select(bits | 0x80000000u, ~bits, (bits & 0x80000000u) != 0u);
}

// The inverse of `ordered_key`.
fn key_to_f32(key: u32) -> f32 {
    return bitcast<f32>(select(~key, key & 0x7fffffffu, (key & 0x80000000u) != 0u));
}

// The keys of +inf and -inf: an empty set's bounds decode to (+inf, -inf), as on the CPU.
const KEY_POSITIVE_INFINITY: u32 = 0xff800000u;
const KEY_NEGATIVE_INFINITY: u32 = 0x007fffffu;
