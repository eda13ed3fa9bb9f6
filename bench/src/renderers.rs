//! One renderer per worker thread, and the scene last uploaded to it (shared by every command
//! that renders over many episodes or houses: `run`, `bench run`, `episodes generate`).

use std::cell::RefCell;
use std::sync::Arc;

use anyhow::{Context, Result};
use ieve_sim::env::World;
use ieve_sim::render::{GpuScene, Renderer, RendererOptions};

/// A worker thread's renderer and the scene last uploaded to it.
pub struct ThreadRenderer {
    pub renderer: Renderer,
    scene: Option<(String, Arc<GpuScene>)>,
}

thread_local! {
    static RENDERER: RefCell<Option<ThreadRenderer>> = const { RefCell::new(None) };
}

impl ThreadRenderer {
    /// `world`'s scene on this renderer, uploaded on first use (the previous scene is freed
    /// first).
    pub fn scene(&mut self, world: &World) -> Result<Arc<GpuScene>> {
        if let Some((name, gpu)) = &self.scene
            && *name == world.scene.name
        {
            return Ok(Arc::clone(gpu));
        }
        self.scene = None;
        let gpu = Arc::new(self.renderer.upload(&world.scene)?);
        self.scene = Some((world.scene.name.clone(), Arc::clone(&gpu)));
        Ok(gpu)
    }
}

/// Drops this thread's renderer (after a panic it may be mid-frame); the next use makes a
/// fresh one.
pub fn reset_renderer() {
    RENDERER.with(|c| c.replace(None));
}

/// Frees, when dropped, the renderer of every worker thread of `pool` (the global pool when
/// `None`) and of this thread, and waits for it. rayon does not join its workers when a pool is
/// dropped, and the global pool's are never joined: a renderer left in a worker's thread-local
/// was freed by that thread's destructors while `main` ran the process's exit handlers, and the
/// driver's teardown racing its own `atexit` handlers crashed finished runs at exit (issue 19).
pub struct ReleaseRenderers<'a>(pub Option<&'a rayon::ThreadPool>);

impl Drop for ReleaseRenderers<'_> {
    fn drop(&mut self) {
        match self.0 {
            Some(pool) => pool.broadcast(|_| reset_renderer()),
            None => rayon::broadcast(|_| reset_renderer()),
        };
        reset_renderer();
    }
}

/// Runs `f` with this thread's renderer, created on first use.
pub fn with_renderer<T>(f: impl FnOnce(&mut ThreadRenderer) -> Result<T>) -> Result<T> {
    RENDERER.with(|cell| {
        let mut slot = cell.borrow_mut();
        if slot.is_none() {
            *slot = Some(ThreadRenderer {
                renderer: Renderer::new(&RendererOptions::default())?,
                scene: None,
            });
        }
        f(slot.as_mut().context("renderer slot")?)
    })
}
