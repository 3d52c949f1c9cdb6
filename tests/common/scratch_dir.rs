//! [`ScratchDir`], shared by the integration tests (`tests/common/mod.rs`) and the crate's
//! unit tests (`src/scene/loader_tests.rs` includes this file by path).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh scratch directory in the system temp dir, removed with its contents on drop;
/// derefs to its `Path`.
pub struct ScratchDir {
    path: PathBuf,
}

impl ScratchDir {
    /// `gridrt-<name>-<pid>-<n>`: unique per test process and per call within it.
    pub fn new(name: &str) -> ScratchDir {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("gridrt-{name}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        ScratchDir { path }
    }
}

impl std::ops::Deref for ScratchDir {
    type Target = Path;

    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for ScratchDir {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}
