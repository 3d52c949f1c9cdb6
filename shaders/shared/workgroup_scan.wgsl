// Scans across one workgroup of WORKGROUP_SIZE invocations, one value each, in workgroup
// memory (no subgroup operations, so it runs on every backend). Raking keeps the barriers to
// six: RAKE_WIDTH invocations each scan RAKE_WIDTH consecutive values serially, one scans the
// rakers' totals, and every invocation combines the two. Barriers dominate on CPU devices
// such as lavapipe, while the short serial runs cost little on GPUs. Call from uniform
// control flow.

const WORKGROUP_SIZE: u32 = 256u;
// sqrt(WORKGROUP_SIZE).
const RAKE_WIDTH: u32 = 16u;

var<workgroup> scan_flags: array<u32, WORKGROUP_SIZE>;
var<workgroup> scan_values: array<u32, WORKGROUP_SIZE>;
var<workgroup> rake_flags: array<u32, RAKE_WIDTH>;
var<workgroup> rake_values: array<u32, RAKE_WIDTH>;

// The segmented operator: (f1, v1) + (f2, v2) = (f1 | f2, f2 ? v2 : v1 + v2).
fn combine_segmented(earlier: vec2<u32>, later: vec2<u32>) -> vec2<u32> {
    return vec2<u32>(earlier.x | later.x, select(earlier.y + later.y, later.y, later.x != 0u));
}

// Inclusive scan of (head flag, value) pairs under the segmented operator: returns whether a
// head lies in [0, lid] and the sum since the last head. Afterwards scan_flags / scan_values
// hold every invocation's result until the next call.
fn workgroup_inclusive_segmented_scan(lid: u32, flag: u32, value: u32) -> vec2<u32> {
    // Another invocation may still read the previous call's results.
    workgroupBarrier();
    scan_flags[lid] = flag;
    scan_values[lid] = value;
    workgroupBarrier();
    if lid < RAKE_WIDTH {
        var running = vec2<u32>(0u, 0u);
        for (var k = 0u; k < RAKE_WIDTH; k++) {
            let i = lid * RAKE_WIDTH + k;
            running = combine_segmented(running, vec2<u32>(scan_flags[i], scan_values[i]));
            scan_flags[i] = running.x;
            scan_values[i] = running.y;
        }
        rake_flags[lid] = running.x;
        rake_values[lid] = running.y;
    }
    workgroupBarrier();
    if lid == 0u {
        // Exclusive scan of the rakers' totals, in place.
        var running = vec2<u32>(0u, 0u);
        for (var k = 0u; k < RAKE_WIDTH; k++) {
            let total = vec2<u32>(rake_flags[k], rake_values[k]);
            rake_flags[k] = running.x;
            rake_values[k] = running.y;
            running = combine_segmented(running, total);
        }
    }
    workgroupBarrier();
    let raker = lid / RAKE_WIDTH;
    let result = combine_segmented(
        vec2<u32>(rake_flags[raker], rake_values[raker]),
        vec2<u32>(scan_flags[lid], scan_values[lid]),
    );
    workgroupBarrier();
    scan_flags[lid] = result.x;
    scan_values[lid] = result.y;
    workgroupBarrier();
    return result;
}

// Inclusive sum across the workgroup; scan_values then holds every invocation's result.
fn workgroup_inclusive_sum(lid: u32, value: u32) -> u32 {
    return workgroup_inclusive_segmented_scan(lid, 0u, value).y;
}
