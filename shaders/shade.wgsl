// Whitted-style shading of the primary hits: Lambertian diffuse under point and spot lights
// (inverse-square falloff, glTF KHR_lights_punctual range window and smooth cone falloff),
// each light counted where its bit in the shadow mask says it reaches the point unoccluded,
// diffuse textures sampled with UVs, smooth vertex normals where given, emission and a small
// ambient term. Writes the tonemapped sRGB RGBA8 image and, where the frame reads them, the
// linear HDR radiance (read back or added to by the bounces) and the shading normal (read
// back). One invocation per pixel of the primary (pinhole) camera. Checked against
// closed-form radiance in `tests/shading.rs`.
//
// llvmpipe runs every branch and loop body for every invocation and reads storage buffers one
// lane at a time, so what the CPU knows of the frame is compiled in (`Shading` builds one
// pipeline per case): which outputs are written, whether hits spawn secondary rays, whether
// any material is textured, whether any vertex has a normal (the dragon and the bunny have
// none: their 9 normal components a pixel are not loaded), and, for a few lights, their count,
// the lights then read from a uniform table at constant offsets (one scalar load each, not a
// load per lane).

#import "shared/dispatch.wgsl"
#import "shared/surface.wgsl"

@group(0) @binding(0) var<uniform> params: ShadeParams;
@group(0) @binding(1) var<uniform> camera: GpuCamera;
// Read as the struct, not as `RayHitWords`: with the vector, each of shading's empty
// dispatches took ~2 ms on lavapipe where it takes ~0.1 (unexplained; BENCHMARKS.md).
@group(0) @binding(2) var<storage, read> hits: array<RayHit>;
@group(0) @binding(3) var<storage, read> triangles: array<Triangle>;
// Texture coordinates, one per vertex.
@group(0) @binding(4) var<storage, read> uvs: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read> normals: array<vec4<f32>>;
// World positions, one per vertex: the corners of the triangles `surface_at` meets.
@group(0) @binding(6) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> materials: array<GpuMaterial>;
@group(0) @binding(8) var<storage, read> lights: array<GpuLight>;
@group(0) @binding(9) var<storage, read> textures: array<TextureInfo>;
// RGBA8 texels, sRGB encoded, packed little-endian (r in the low byte).
@group(0) @binding(10) var<storage, read> texels: array<u32>;
@group(0) @binding(11) var<storage, read_write> radiance_out: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read_write> rgba8_out: array<u32>;
// The shading normal (facing the viewer) per pixel; zero for a miss.
@group(0) @binding(13) var<storage, read_write> normal_out: array<vec4<f32>>;
// Bit (light % 32) of word (light / 32) * pixels + pixel: the light reaches the pixel's point
// and nothing occludes it (written by the shadow passes).
@group(0) @binding(14) var<storage, read> shadow_mask: array<u32>;
// The frame's lights again, the first `TABLE_LIGHTS` of them (`LIGHT_TABLE_CAPACITY` in
// `src/render/shading.rs`).
const LIGHT_TABLE_CAPACITY: u32 = 4u;
@group(0) @binding(15) var<uniform> light_table: array<GpuLight, LIGHT_TABLE_CAPACITY>;

// Whether the frame reads the linear radiance and the shading normals.
override WRITE_RADIANCE: bool = true;
override WRITE_NORMALS: bool = true;
// `params.bounces > 0`: the local term leaves the mirror's and transmission's share.
override SPAWNS: bool = false;
// Whether any material has a texture.
override TEXTURED: bool = true;
// Whether any vertex has a nonzero normal (rest or morph target).
override SMOOTH_NORMALS: bool = true;
// 1 to LIGHT_TABLE_CAPACITY: the frame has exactly that many lights, read from `light_table`; 0: any number
// (`params.light_count`), read from `lights`.
override TABLE_LIGHTS: u32 = 0u;

// Adds light `i`'s irradiance where the shadow mask lets it reach the pixel's point.
fn add_light(irradiance: ptr<function, vec3<f32>>, s: Surface, pixel: u32, i: u32, light: GpuLight) {
    let pixels = camera.width * camera.height;
    if (shadow_mask[(i / 32u) * pixels + pixel] & (1u << (i % 32u))) != 0u {
        *irradiance += direct_light(s, light);
    }
}

// Radiance towards the camera; also stores the shading normal of `pixel` when asked to.
fn shade_hit(pixel: u32, hit: RayHit, direction: vec3<f32>) -> vec3<f32> {
    let s = surface_of(hit, direction, TEXTURED, SMOOTH_NORMALS);
    if WRITE_NORMALS {
        normal_out[pixel] = vec4<f32>(s.normal, 0.0);
    }
    if !s.hit {
        return params.background;
    }
    var irradiance = vec3<f32>(0.0);
    if TABLE_LIGHTS == 0u {
        // Bounded by the buffer too: a bound from the uniform alone would have lavapipe
        // compile the kernel again at every dispatch (`tests/common/uniform_branches.rs`).
        for (var i = 0u; i < min(params.light_count, arrayLength(&lights)); i++) {
            add_light(&irradiance, s, pixel, i, lights[i]);
        }
    } else {
        // Spelled out, so each table index is a constant.
        add_light(&irradiance, s, pixel, 0u, light_table[0]);
        if TABLE_LIGHTS > 1u {
            add_light(&irradiance, s, pixel, 1u, light_table[1]);
        }
        if TABLE_LIGHTS > 2u {
            add_light(&irradiance, s, pixel, 2u, light_table[2]);
        }
        if TABLE_LIGHTS > 3u {
            add_light(&irradiance, s, pixel, 3u, light_table[3]);
        }
    }
    return local_radiance(s, irradiance, SPAWNS);
}

fn write_radiance(pixel: u32, radiance: vec3<f32>) {
    write_encoded(pixel, radiance, encode_pixel(radiance));
}

// `write_radiance` with the pixel already encoded (`shade_misses` encodes its one colour once).
fn write_encoded(pixel: u32, radiance: vec3<f32>, encoded: u32) {
    if WRITE_RADIANCE {
        radiance_out[pixel] = vec4<f32>(radiance, 1.0);
    }
    rgba8_out[pixel] = encoded;
}

fn shade_pixel(x: u32, y: u32) {
    let pixel = y * camera.width + x;
    write_radiance(pixel, shade_hit(pixel, hits[pixel], pinhole_pixel_ray(camera, x, y)));
}

// Every pixel.
@compute @workgroup_size(8, 8)
fn shade(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= camera.width || id.y >= camera.height {
        return;
    }
    shade_pixel(id.x, id.y);
}

// With the camera grid's tiles (`Shading::set_tiles`), where a quarter of them or more hold
// no pairs (the grid decides per frame, `GpuCameraGrid::pixel_dispatch`; else `shade` runs):
// `shade_misses` over the tiles without pairs (MISS_BATCH_TILES a workgroup) and
// `shade_tiles` over the others, a workgroup a tile (`GpuCameraGrid::tile_lists`: every tile
// once). A tile without pairs is all misses, and llvmpipe runs a miss through all
// of `shade_hit` (masked) when it shares a SIMD step with hits, so misses would cost as much
// as hits; on a model seen from outside most tiles are empty (BENCHMARKS.md). Outputs are
// those of `shade`, bit for bit.

// The camera grid's tile side, pixels (at most 16).
override TILE_SIZE: u32 = 8u;
// Tiles (column, row) with pairs from the front, the others from the back (each dispatched
// indirectly over its count).
@group(0) @binding(16) var<storage, read> tile_lists: array<vec2<u32>>;

// Pixel `lid` (row-major) of the tile that workgroup (`wid`, `nwg`) takes from the front of
// `tile_lists` (the occupied tiles), in x and y, with z = 0 past the tiles or outside the
// image. A dispatch (folded into 2D, or `shade_misses`' batches of tiles) reaches past a
// part's listed tiles into the other part: `shade_misses` runs first, so `shade_tiles`
// overwrites what it writes there, and `shade_tiles` shades the empty tiles it reaches as the
// misses they are.
// Comparing with the uniform tile count, not a part's count, spares a load.
fn listed_pixel(wid: vec3<u32>, nwg: vec3<u32>, lid: u32) -> vec3<u32> {
    let entry = linear_workgroup_id(wid, nwg);
    if entry >= params.tile_count {
        return vec3<u32>(0u);
    }
    let tile = tile_lists[entry];
    let p = tile * TILE_SIZE + vec2<u32>(lid % TILE_SIZE, lid / TILE_SIZE);
    return vec3<u32>(p, select(0u, 1u, p.x < camera.width && p.y < camera.height));
}

@compute @workgroup_size(TILE_SIZE * TILE_SIZE)
fn shade_tiles(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let p = listed_pixel(wid, nwg, lid);
    if p.z != 0u {
        shade_pixel(p.x, p.y);
    }
}

// Empty tiles a `shade_misses` workgroup writes, an invocation a tile column (as the trace's
// `store_empty_tiles`): llvmpipe's fixed cost per workgroup was most of a miss tile's.
override MISS_BATCH_TILES: u32 = 256u / TILE_SIZE;

@compute @workgroup_size(TILE_SIZE * MISS_BATCH_TILES)
fn shade_misses(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let entry = linear_workgroup_id(wid, nwg) * MISS_BATCH_TILES + lid / TILE_SIZE;
    if entry >= params.tile_count {
        return;
    }
    let tile = tile_lists[params.tile_count - 1u - entry];
    let x = tile.x * TILE_SIZE + lid % TILE_SIZE;
    if x >= camera.width {
        return;
    }
    let encoded = encode_pixel(params.background);
    for (var row = 0u; row < TILE_SIZE; row++) {
        let y = tile.y * TILE_SIZE + row;
        if y < camera.height {
            let pixel = y * camera.width + x;
            if WRITE_NORMALS {
                normal_out[pixel] = vec4<f32>(0.0);
            }
            write_encoded(pixel, params.background, encoded);
        }
    }
}
