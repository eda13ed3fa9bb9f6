//! Rust values to Python ones: observations to dicts of numpy arrays (the arrays take over the
//! Rust buffers, no copy), measures to dicts.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use ieve_sim::metrics::EpisodeResult;

use crate::core::{Observed, Oracle};

/// The observation keys a Python environment returns (besides `instance_imagegoal`, which the
/// Python side keeps per episode).
#[derive(Clone, Copy, Debug)]
pub struct Keys {
    pub rgb: bool,
    pub privileged: bool,
}

/// `v` as an `h × w × c` array, without copying.
pub fn image<'py, T: numpy::Element>(
    py: Python<'py>,
    v: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, v)
        .reshape(shape.to_vec())?
        .into_any())
}

/// One observation as a dict: `rgb` (H × W × 3 uint8, when asked for), `depth` (H × W × 1
/// float32, metres), `gps` (2, float32: forward, right of the start pose, metres), `compass` (1,
/// float32, radians, left positive), and, privileged, `instance` (H × W × 1 uint32), `semantic`
/// (H × W × 1 uint8), `geodesic_distance` (1, float32, metres) and `shortest_path_action` (4,
/// float32). The arrays take over the observation's buffers.
pub fn obs_dict<'py>(py: Python<'py>, o: Observed, keys: Keys) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (h, w) = (o.obs.height as usize, o.obs.width as usize);
    if keys.rgb {
        let rgb = o.obs.rgb.unwrap_or_else(|| vec![0; h * w * 3]);
        d.set_item("rgb", image(py, rgb, &[h, w, 3])?)?;
    }
    d.set_item("depth", image(py, o.obs.depth_m, &[h, w, 1])?)?;
    d.set_item("gps", image(py, o.obs.gps_m.to_vec(), &[2])?)?;
    d.set_item("compass", image(py, vec![o.obs.compass_rad], &[1])?)?;
    if keys.privileged {
        let instance = o.obs.instance.unwrap_or_else(|| vec![0; h * w]);
        let semantic = o.semantic.unwrap_or_else(|| vec![0; h * w]);
        let oracle = o.oracle.unwrap_or(Oracle {
            geodesic_distance_m: f32::INFINITY,
            shortest_path_action: [0.0; 4],
        });
        d.set_item("instance", image(py, instance, &[h, w, 1])?)?;
        d.set_item("semantic", image(py, semantic, &[h, w, 1])?)?;
        d.set_item(
            "geodesic_distance",
            image(py, vec![oracle.geodesic_distance_m], &[1])?,
        )?;
        d.set_item(
            "shortest_path_action",
            image(py, oracle.shortest_path_action.to_vec(), &[4])?,
        )?;
    }
    Ok(d)
}

/// The stacked observation arrays of `n` environments (the keys of [`obs_dict`], with a first
/// axis of `n`), allocated before the environments step so that each writes its own rows on
/// its own thread: the copy into the batch runs in parallel, not after.
pub struct Batch<'py> {
    arrays: Vec<(&'static str, Bound<'py, PyAny>)>,
    rows: Vec<Rows<'py>>,
}

/// One environment's rows of a [`Batch`].
pub struct Rows<'a> {
    rgb: Option<&'a mut [u8]>,
    depth: &'a mut [f32],
    gps: &'a mut [f32],
    compass: &'a mut [f32],
    instance: Option<&'a mut [u32]>,
    semantic: Option<&'a mut [u8]>,
    geodesic: Option<&'a mut [f32]>,
    action: Option<&'a mut [f32]>,
}

fn copy<T: Copy>(to: &mut [T], from: &[T], key: &str) -> Result<(), String> {
    if to.len() != from.len() {
        return Err(format!(
            "{key}: {} values for a batch row of {}",
            from.len(),
            to.len()
        ));
    }
    to.copy_from_slice(from);
    Ok(())
}

impl Rows<'_> {
    /// Writes `o` into these rows.
    /// Writes `o` into these rows (every value: the batch is not initialised; what `o` lacks
    /// is written as 0, a missing geodesic distance as infinity).
    pub fn fill(&mut self, o: &Observed) -> Result<(), String> {
        fn opt<T: Copy + Default>(
            to: &mut Option<&mut [T]>,
            from: Option<&[T]>,
            key: &str,
        ) -> Result<(), String> {
            match (to, from) {
                (Some(to), Some(from)) => copy(to, from, key),
                (Some(to), None) => {
                    to.fill(T::default());
                    Ok(())
                }
                (None, _) => Ok(()),
            }
        }
        opt(&mut self.rgb, o.obs.rgb.as_deref(), "rgb")?;
        copy(self.depth, &o.obs.depth_m, "depth")?;
        copy(self.gps, &o.obs.gps_m, "gps")?;
        copy(self.compass, &[o.obs.compass_rad], "compass")?;
        opt(&mut self.instance, o.obs.instance.as_deref(), "instance")?;
        opt(&mut self.semantic, o.semantic.as_deref(), "semantic")?;
        let (d, a) = match &o.oracle {
            Some(or) => (or.geodesic_distance_m, or.shortest_path_action),
            None => (f32::INFINITY, [0.0; 4]),
        };
        opt(&mut self.geodesic, Some(&[d]), "geodesic_distance")?;
        opt(&mut self.action, Some(&a), "shortest_path_action")?;
        Ok(())
    }
}

/// `n` rows of `shape` (after the first axis), not initialised (a zeroed array costs a page
/// fault per page on every step; [`Rows::fill`] writes every value), and each row's slice.
///
/// Safety of the slices: the array is new and not yet visible to Python; the rows are disjoint.
fn rows_of<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    arrays: &mut Vec<(&'static str, Bound<'py, PyAny>)>,
    key: &'static str,
    n: usize,
    shape: &[usize],
) -> PyResult<Vec<&'py mut [T]>> {
    let dims = [&[n], shape].concat();
    // SAFETY: uninitialised, every element is written by `Rows::fill` before Python sees it.
    let a = unsafe { numpy::PyArrayDyn::<T>::new(py, dims, false) };
    let len: usize = shape.iter().product();
    // SAFETY: see above; the data lives as long as the array, which `arrays` keeps until the
    // batch is handed to Python (after the rows are written).
    let data: &'py mut [T] = unsafe { std::slice::from_raw_parts_mut(a.data(), n * len) };
    arrays.push((key, a.into_any()));
    Ok(data.chunks_mut(len.max(1)).collect())
}

impl<'py> Batch<'py> {
    /// Rows for `n` environments of `h × w` pixels.
    pub fn new(py: Python<'py>, n: usize, h: usize, w: usize, keys: Keys) -> PyResult<Batch<'py>> {
        let mut arrays = Vec::new();
        let a = &mut arrays;
        // Keys not asked for have no rows (their iterators yield None).
        let mut rgb = if keys.rgb {
            rows_of::<u8>(py, a, "rgb", n, &[h, w, 3])?
        } else {
            Vec::new()
        }
        .into_iter();
        let mut depth = rows_of::<f32>(py, a, "depth", n, &[h, w, 1])?.into_iter();
        let mut gps = rows_of::<f32>(py, a, "gps", n, &[2])?.into_iter();
        let mut compass = rows_of::<f32>(py, a, "compass", n, &[1])?.into_iter();
        let p = keys.privileged;
        let mut instance = Vec::new().into_iter();
        let mut semantic = Vec::new().into_iter();
        let mut geodesic = Vec::new().into_iter();
        let mut action = Vec::new().into_iter();
        if p {
            instance = rows_of::<u32>(py, a, "instance", n, &[h, w, 1])?.into_iter();
            semantic = rows_of::<u8>(py, a, "semantic", n, &[h, w, 1])?.into_iter();
            geodesic = rows_of::<f32>(py, a, "geodesic_distance", n, &[1])?.into_iter();
            action = rows_of::<f32>(py, a, "shortest_path_action", n, &[4])?.into_iter();
        }
        let mut rows = Vec::with_capacity(n);
        for _ in 0..n {
            let missing = || pyo3::exceptions::PyRuntimeError::new_err("batch rows");
            rows.push(Rows {
                rgb: rgb.next(),
                depth: depth.next().ok_or_else(missing)?,
                gps: gps.next().ok_or_else(missing)?,
                compass: compass.next().ok_or_else(missing)?,
                instance: instance.next(),
                semantic: semantic.next(),
                geodesic: geodesic.next(),
                action: action.next(),
            });
        }
        Ok(Batch { arrays, rows })
    }

    /// Each environment's rows, to write on its thread; then [`Batch::finish`].
    pub fn rows(&mut self) -> Vec<Rows<'py>> {
        std::mem::take(&mut self.rows)
    }

    /// The arrays as an observation dict.
    pub fn finish(self) -> PyResult<Bound<'py, PyDict>> {
        let py = match self.arrays.first() {
            Some((_, a)) => a.py(),
            None => return Err(pyo3::exceptions::PyRuntimeError::new_err("empty batch")),
        };
        let d = PyDict::new(py);
        for (k, a) in self.arrays {
            d.set_item(k, a)?;
        }
        Ok(d)
    }
}

/// Habitat's measures of an episode so far (`info` of a step).
pub fn measures_dict<'py>(py: Python<'py>, m: &EpisodeResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("episode_id", &m.episode_id)?;
    d.set_item("scene_id", &m.scene_id)?;
    d.set_item(
        "distance_to_goal",
        m.distance_to_goal_m.map_or(f64::INFINITY, f64::from),
    )?;
    d.set_item("success", m.success)?;
    d.set_item("success_1m", m.success_1m)?;
    d.set_item("spl", m.spl)?;
    d.set_item("soft_spl", m.soft_spl)?;
    d.set_item("collisions", m.collisions)?;
    d.set_item("steps", m.steps)?;
    d.set_item("path_length", m.path_length_m)?;
    d.set_item("clipped_actions", m.clipped_actions)?;
    Ok(d)
}
