// What the windowed accessors (`shared/triangle_corners.wgsl`, `shared/rest_vertices.wgsl`)
// share. `WINDOWS_SPLIT` (`kernel::WINDOWS_SPLIT`) is false while the kernel's windowed
// buffer fits one binding, bound whole as its first window: the second-window branch is then
// compiled away (as a runtime branch it cost ~20% of a trace loop on lavapipe, BENCHMARKS.md
// "Scene scale").
override WINDOWS_SPLIT: bool = true;
