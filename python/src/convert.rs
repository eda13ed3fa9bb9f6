//! Rust values to Python ones: observations to dicts of numpy arrays (the arrays take over the
//! Rust buffers, no copy), measures to dicts.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use ieve_sim::metrics::EpisodeResult;

use crate::core::Observed;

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
/// float32).
pub fn obs_dict<'py>(py: Python<'py>, o: Observed, keys: Keys) -> PyResult<Bound<'py, PyDict>> {
    batch_dict(py, vec![o], keys, false)
}

/// Observations of `n` environments stacked along a first axis (`stacked`), or one unstacked.
pub fn batch_dict<'py>(
    py: Python<'py>,
    all: Vec<Observed>,
    keys: Keys,
    stacked: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let Some(first) = all.first() else {
        return Ok(d);
    };
    let (h, w) = (first.obs.height as usize, first.obs.width as usize);
    let lead: Vec<usize> = if stacked { vec![all.len()] } else { Vec::new() };
    let shape = |rest: &[usize]| [lead.as_slice(), rest].concat();
    let n = all.len();
    let mut rgb = Vec::with_capacity(if keys.rgb { n * h * w * 3 } else { 0 });
    let mut depth = Vec::with_capacity(n * h * w);
    let mut gps = Vec::with_capacity(2 * n);
    let mut compass = Vec::with_capacity(n);
    let mut instance = Vec::new();
    let mut semantic = Vec::new();
    let mut geodesic = Vec::new();
    let mut action = Vec::new();
    if n == 1 {
        // One observation: hand its buffers over as they are.
        let o = all.into_iter().next().expect("one");
        if keys.rgb {
            rgb = o.obs.rgb.unwrap_or_else(|| vec![0; h * w * 3]);
        }
        depth = o.obs.depth_m;
        gps.extend(o.obs.gps_m);
        compass.push(o.obs.compass_rad);
        instance = o.obs.instance.unwrap_or_default();
        semantic = o.semantic.unwrap_or_default();
        if let Some(or) = o.oracle {
            geodesic.push(or.geodesic_distance_m);
            action.extend(or.shortest_path_action);
        }
    } else {
        for o in all {
            if keys.rgb {
                match &o.obs.rgb {
                    Some(c) => rgb.extend_from_slice(c),
                    None => rgb.resize(rgb.len() + h * w * 3, 0),
                }
            }
            depth.extend_from_slice(&o.obs.depth_m);
            gps.extend(o.obs.gps_m);
            compass.push(o.obs.compass_rad);
            if keys.privileged {
                instance.extend(o.obs.instance.unwrap_or_default());
                semantic.extend(o.semantic.unwrap_or_default());
                if let Some(or) = o.oracle {
                    geodesic.push(or.geodesic_distance_m);
                    action.extend(or.shortest_path_action);
                }
            }
        }
    }
    if keys.rgb {
        d.set_item("rgb", image(py, rgb, &shape(&[h, w, 3]))?)?;
    }
    d.set_item("depth", image(py, depth, &shape(&[h, w, 1]))?)?;
    d.set_item("gps", image(py, gps, &shape(&[2]))?)?;
    d.set_item("compass", image(py, compass, &shape(&[1]))?)?;
    if keys.privileged {
        d.set_item("instance", image(py, instance, &shape(&[h, w, 1]))?)?;
        d.set_item("semantic", image(py, semantic, &shape(&[h, w, 1]))?)?;
        d.set_item("geodesic_distance", image(py, geodesic, &shape(&[1]))?)?;
        d.set_item("shortest_path_action", image(py, action, &shape(&[4]))?)?;
    }
    Ok(d)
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
