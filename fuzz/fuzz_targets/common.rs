//! Shared by the targets: an allocator that turns one oversized allocation into a finding, and
//! scratch files (the loaders take paths, so each input is written to a file first).
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;

/// Largest single allocation a target may make, bytes. Without a sanitizer libFuzzer sees no
/// `malloc` sizes, and a zeroed allocation (`vec![0; n]`) never touches its pages, so
/// `-rss_limit_mb` alone misses a file that asks for gigabytes. Set by `FUZZ_MAX_ALLOC_MB`.
fn max_alloc_bytes() -> usize {
    static LIMIT: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *LIMIT.get_or_init(|| {
        std::env::var("FUZZ_MAX_ALLOC_MB")
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
            .unwrap_or(1024)
            << 20
    })
}

/// The system allocator, aborting (a libFuzzer "deadly signal" finding) on an allocation over
/// [`max_alloc_bytes`].
pub struct Bounded;

thread_local! {
    static IN_CHECK: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn check(size: usize) {
    // The limit's first read allocates (env var); skip the check while inside it.
    if size >> 20 < 64 || IN_CHECK.with(|c| c.replace(true)) {
        return;
    }
    let limit = max_alloc_bytes();
    IN_CHECK.with(|c| c.set(false));
    if size > limit {
        eprintln!("==ieve-fuzz== allocation of {size} bytes (over {limit}): unbounded allocation");
        std::process::abort();
    }
}

unsafe impl GlobalAlloc for Bounded {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        check(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        check(layout.size());
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        check(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Bounded = Bounded;

/// This process's scratch folder, created once.
pub fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ieve-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("create the scratch folder");
    dir
}

/// Writes `bytes` to `name` inside the scratch folder and returns its path.
pub fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let path = scratch().join(name);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).expect("create a scratch subfolder");
    }
    std::fs::write(&path, bytes).expect("write the input file");
    path
}
