// Camera grid build, work items of the trace (CPU model: `CameraGrid::trace`, runs of
// `WORK_ITEM_PAIRS`): `count_work_items` gives every tile group whose longest tile has more
// pairs than one run `ceil(longest / work_item_pairs)` work items (else 0: traced whole;
// with one tile per group `finish_cells` does, and this kernel is not dispatched) and lists
// the groups with pairs (column, row; in no fixed order) for the trace, which skips the others
// as `finish_cells`' list of tiles lets it skip empty tiles, and after their exclusive scan
// `prepare_work_items` sizes the work-item dispatches (and those over the lists). The items
// always fit the candidate buffers, which are sized from the pair capacity (see
// `work_item_capacity` in `camera_grid::gpu`), so nothing here can overflow.

#import "shared/dispatch.wgsl"
#import "shared/camera_grid.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<storage, read> tile_ranges: array<vec2<u32>>;
@group(0) @binding(2) var<storage, read_write> group_items: array<u32>;
@group(0) @binding(3) var<storage, read> group_item_offsets: array<u32>;
@group(0) @binding(4) var<storage, read_write> work_item_len: array<u32>;
@group(0) @binding(5) var<storage, read_write> dispatch_args: array<u32>;
// `LISTED_*` words: tiles with and without pairs (`finish_cells`), groups with pairs.
@group(0) @binding(6) var<storage, read_write> tile_list_lens: array<atomic<u32>>;
@group(0) @binding(7) var<uniform> camera: GpuCamera;
// Groups of several tiles: those with pairs (column, row), `LISTED_OCCUPIED_GROUPS` of them.
@group(0) @binding(8) var<storage, read_write> group_lists: array<vec2<u32>>;

fn write_args(offset: u32, args: vec3<u32>) {
    dispatch_args[offset] = args.x;
    dispatch_args[offset + 1u] = args.y;
    dispatch_args[offset + 2u] = args.z;
}

@compute @workgroup_size(GROUP_SIZE)
fn count_work_items(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let group = global_index(lid, wid, nwg);
    if group >= config.groups_x * config.groups_y {
        return;
    }
    let k = config.tiles_per_group;
    let group_x = group % config.groups_x;
    let group_y = group / config.groups_x;
    var longest = 0u;
    // At most 16 tiles.
    for (var i = 0u; i < k * k; i++) {
        let tile_x = group_x * k + i % k;
        let tile_y = group_y * k + i / k;
        if tile_x < config.tiles_x && tile_y < config.tiles_y {
            let range = tile_ranges[tile_y * config.tiles_x + tile_x];
            longest = max(longest, range.y - range.x);
        }
    }
    group_items[group] = group_work_items(config, longest);
    if longest > 0u && config.list_tiles != 0u {
        group_lists[atomicAdd(&tile_list_lens[LISTED_OCCUPIED_GROUPS], 1u)] = vec2<u32>(group_x, group_y);
    }
}

@compute @workgroup_size(1)
fn prepare_work_items() {
    let last = config.groups_x * config.groups_y - 1u;
    let total = group_item_offsets[last] + group_items[last];
    work_item_len[0] = total;
    write_args(DISPATCH_PER_WORK_ITEM, fold_dispatch(total));
    let empty_tiles = atomicLoad(&tile_list_lens[LISTED_EMPTY_TILES]);
    let occupied_tiles = atomicLoad(&tile_list_lens[LISTED_OCCUPIED_TILES]);
    let occupied = fold_dispatch(occupied_tiles);
    write_args(DISPATCH_OCCUPIED_TILES, occupied);
    write_args(DISPATCH_OCCUPIED_TILE_BATCHES, fold_dispatch(div_ceil(occupied_tiles, direct_batch_tiles(config.tile_size))));
    write_args(DISPATCH_EMPTY_TILES, fold_dispatch(div_ceil(empty_tiles, empty_batch_tiles(config.tile_size))));
    write_args(DISPATCH_OCCUPIED_GROUPS, fold_dispatch(atomicLoad(&tile_list_lens[LISTED_OCCUPIED_GROUPS])));
    // `GpuCameraGrid::pixel_dispatch`: per tile only where a quarter of the tiles or more
    // are empty.
    let none = vec3<u32>(0u);
    if empty_tiles * 4u >= config.tiles_x * config.tiles_y {
        write_args(DISPATCH_PIXELS_WHOLE, none);
        write_args(DISPATCH_PIXELS_OCCUPIED, occupied);
        // `shade_misses`' MISS_BATCH_TILES (`shade.wgsl`) tiles a workgroup.
        write_args(DISPATCH_PIXELS_EMPTY, fold_dispatch(div_ceil(empty_tiles, empty_batch_tiles(config.tile_size))));
    } else {
        write_args(DISPATCH_PIXELS_WHOLE, vec3<u32>(div_ceil(camera.width, 8u), div_ceil(camera.height, 8u), 1u));
        write_args(DISPATCH_PIXELS_OCCUPIED, none);
        write_args(DISPATCH_PIXELS_EMPTY, none);
    }
}
