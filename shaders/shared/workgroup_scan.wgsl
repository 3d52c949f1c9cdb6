// Scans across one workgroup of WORKGROUP_SIZE invocations (Hillis-Steele in workgroup memory;
// no subgroup operations, so it runs on every backend). Call from uniform control flow.

const WORKGROUP_SIZE: u32 = 256u;

var<workgroup> scan_flags: array<u32, WORKGROUP_SIZE>;
var<workgroup> scan_values: array<u32, WORKGROUP_SIZE>;

// Inclusive scan of (head flag, value) pairs under the segmented operator
// (f1, v1) + (f2, v2) = (f1 | f2, f2 ? v2 : v1 + v2): returns whether a head lies in
// [0, lid] and the sum since the last head. Afterwards scan_flags / scan_values hold every
// invocation's result until the next call.
fn workgroup_inclusive_segmented_scan(lid: u32, flag: u32, value: u32) -> vec2<u32> {
    var f = flag;
    var v = value;
    // Another invocation may still read the previous call's results.
    workgroupBarrier();
    scan_flags[lid] = f;
    scan_values[lid] = v;
    for (var offset = 1u; offset < WORKGROUP_SIZE; offset = offset << 1u) {
        workgroupBarrier();
        let has_earlier = lid >= offset;
        var earlier_flag = 0u;
        var earlier_value = 0u;
        if has_earlier {
            earlier_flag = scan_flags[lid - offset];
            earlier_value = scan_values[lid - offset];
        }
        workgroupBarrier();
        if has_earlier {
            v = select(earlier_value + v, v, f != 0u);
            f = f | earlier_flag;
            scan_flags[lid] = f;
            scan_values[lid] = v;
        }
    }
    workgroupBarrier();
    return vec2<u32>(f, v);
}

// Inclusive sum across the workgroup; scan_values then holds every invocation's result.
fn workgroup_inclusive_sum(lid: u32, value: u32) -> u32 {
    return workgroup_inclusive_segmented_scan(lid, 0u, value).y;
}
