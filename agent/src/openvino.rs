//! The second inference runtime: OpenVINO's C API (the `openvino` crate, linked at run time),
//! loading the same ONNX files as ONNX Runtime. Its CPU plugin runs bf16 on AMX, which makes
//! LightGlue's layers ~4× and DISK ~2× faster than f32 on CPUs that have it.
//!
//! The library comes from the pinned PyPI `openvino` wheel, copied by the set-up into
//! `<models>/openvino/` (or named by `IEVE_OPENVINO_LIB`, a file or a folder); it is loaded once
//! per process, before the first OpenVINO call.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use openvino::{
    CompiledModel, Core, DeviceType, ElementType, InferRequest, RwPropertyKey, Shape, Tensor,
};

use crate::onnx::{Input, OnnxError, Output, Precision};

/// The environment variable that names the OpenVINO C library (or its folder).
pub const LIBRARY_VAR: &str = "IEVE_OPENVINO_LIB";

/// Folder of `<models>` the set-up copies the OpenVINO libraries into.
const FOLDER: &str = "openvino";

/// The C library's file name prefix (the wheel's is versioned: `libopenvino_c.so.2641`).
const LIBRARY_PREFIX: &str = "libopenvino_c.so";

static LOADED: OnceLock<Result<PathBuf, String>> = OnceLock::new();
static LOADING: Mutex<()> = Mutex::new(());

/// The C library in `dir`: `libopenvino_c.so`, else the first versioned one.
fn library_in(dir: &Path) -> Option<PathBuf> {
    let plain = dir.join(LIBRARY_PREFIX);
    if plain.is_file() {
        return Some(plain);
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|f| f.to_str())
                .is_some_and(|f| f.starts_with(LIBRARY_PREFIX))
        })
        .collect();
    found.sort();
    found.into_iter().next()
}

/// Loads the OpenVINO C library once per process: `IEVE_OPENVINO_LIB` (a file, or a folder
/// holding it), else `<models>/openvino/`. A missing library is not remembered; one that fails
/// to load is.
fn ensure_library(models: &Path) -> Result<(), OnnxError> {
    let _guard = LOADING.lock().unwrap_or_else(|p| p.into_inner());
    if LOADED.get().is_none() {
        let named = std::env::var_os(LIBRARY_VAR).map(PathBuf::from);
        let where_ = named.clone().unwrap_or_else(|| models.join(FOLDER));
        let path = if where_.is_dir() {
            library_in(&where_)
        } else if where_.is_file() {
            Some(where_.clone())
        } else {
            None
        };
        let Some(path) = path else {
            return Err(OnnxError::MissingOpenvino {
                path: where_
                    .join(format!("{LIBRARY_PREFIX}*"))
                    .display()
                    .to_string(),
            });
        };
        let shown = path.display().to_string();
        let loaded = openvino_sys::library::load_from(&path)
            .map(|()| path.clone())
            .map_err(|e| format!("{shown}: {e}"));
        let _ = LOADED.set(loaded);
    }
    match LOADED.get().expect("set above") {
        Ok(_) => Ok(()),
        Err(message) => Err(OnnxError::OpenvinoRuntime {
            message: message.clone(),
        }),
    }
}

/// Describes an OpenVINO error with the library's last message.
fn describe(e: &dyn std::fmt::Display) -> String {
    match openvino::get_last_error_message() {
        Some(m) if !m.trim().is_empty() => format!("{e}: {}", m.trim()),
        _ => e.to_string(),
    }
}

/// Input shapes whose prepared kernels OpenVINO's CPU plugin keeps per model: the fixed-size
/// extractor inputs repeat, LightGlue's point counts seldom do.
const RUNTIME_CACHE_SHAPES: &str = "32";

/// What the models of one matcher share: the OpenVINO core, set up for one precision and
/// thread count.
pub(crate) struct Loader {
    core: Core,
}

impl Loader {
    pub fn new(models: &Path, precision: Precision, threads: usize) -> Result<Loader, OnnxError> {
        ensure_library(models)?;
        let err = |e: &dyn std::fmt::Display| OnnxError::OpenvinoRuntime {
            message: describe(e),
        };
        let mut core = Core::new().map_err(|e| err(&e))?;
        let hint = match precision {
            Precision::F32 => "f32",
            Precision::Bf16 => "bf16",
        };
        let threads = threads.max(1).to_string();
        let properties: [(RwPropertyKey, &str); 7] = [
            // Without the hint the CPU plugin picks bf16 on its own where AMX is present.
            (RwPropertyKey::HintInferencePrecision, hint),
            (RwPropertyKey::InferenceNumThreads, &threads),
            (RwPropertyKey::NumStreams, "1"),
            (RwPropertyKey::HintPerformanceMode, "LATENCY"),
            // Pinned threads fight the renderer and the other episodes on a small CPU.
            (RwPropertyKey::HintEnableCpuPinning, "NO"),
            // Subnormals (attention probabilities) cost x86 cores ~100 cycles an operation.
            (
                RwPropertyKey::Other("CPU_DENORMALS_OPTIMIZATION".into()),
                "YES",
            ),
            // The plugin keeps the kernels it prepared for each input shape (default: 5,000
            // shapes a model, ~2 MB each for a LightGlue layer). LightGlue's point counts
            // change with every view and its pruning, so shapes seldom repeat and the cache
            // only grew: a re-ID evaluation reached 7.6 GB over 700 pairs.
            (
                RwPropertyKey::Other("CPU_RUNTIME_CACHE_CAPACITY".into()),
                RUNTIME_CACHE_SHAPES,
            ),
        ];
        for (key, value) in properties {
            core.set_property(&DeviceType::CPU, &key, value)
                .map_err(|e| OnnxError::OpenvinoRuntime {
                    message: format!("CPU property {} = {value}: {}", key.as_ref(), describe(&e)),
                })?;
        }
        Ok(Loader { core })
    }

    /// Reads and compiles the ONNX file at `path` for the CPU.
    pub fn load(&mut self, path: &Path) -> Result<Session, OnnxError> {
        let err = |e: &dyn std::fmt::Display| OnnxError::Ort {
            model: path.display().to_string(),
            message: format!("OpenVINO: {}", describe(e)),
        };
        let shown = path.to_str().ok_or_else(|| {
            OnnxError::BadInput(format!("model path {} is not UTF-8", path.display()))
        })?;
        let model = self
            .core
            .read_model_from_file(shown, "")
            .map_err(|e| err(&e))?;
        let names = |inputs: bool| -> Result<Vec<String>, OnnxError> {
            let n = if inputs {
                model.get_inputs_len()
            } else {
                model.get_outputs_len()
            }
            .map_err(|e| err(&e))?;
            (0..n)
                .map(|i| {
                    let node = if inputs {
                        model.get_input_by_index(i)
                    } else {
                        model.get_output_by_index(i)
                    }
                    .map_err(|e| err(&e))?;
                    node.get_name().map_err(|e| err(&e))
                })
                .collect()
        };
        let inputs = names(true)?;
        let outputs = names(false)?;
        let mut compiled = self
            .core
            .compile_model(&model, DeviceType::CPU)
            .map_err(|e| err(&e))?;
        let request = compiled.create_infer_request().map_err(|e| err(&e))?;
        Ok(Session {
            _compiled: compiled,
            request,
            inputs,
            outputs,
        })
    }
}

/// One compiled model and its inference request.
pub(crate) struct Session {
    _compiled: CompiledModel,
    request: InferRequest,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
}

impl Session {
    /// Runs the model on f32 inputs; outputs in the order asked, as f32 (integer outputs are
    /// converted: exact below 2^24).
    pub fn run(
        &mut self,
        model: &str,
        inputs: Vec<Input<'_>>,
        outputs: &[&str],
    ) -> Result<Vec<Output>, OnnxError> {
        let err = |e: &dyn std::fmt::Display| OnnxError::Ort {
            model: model.to_string(),
            message: format!("OpenVINO: {}", describe(e)),
        };
        for (name, shape, data) in inputs {
            let dims: Vec<i64> = shape.iter().map(|&d| d as i64).collect();
            let shape = Shape::new(&dims).map_err(|e| err(&e))?;
            let mut tensor = Tensor::new(ElementType::F32, &shape).map_err(|e| err(&e))?;
            tensor
                .get_data_mut::<f32>()
                .map_err(|e| err(&e))?
                .copy_from_slice(&data);
            self.request
                .set_tensor(name, &tensor)
                .map_err(|e| err(&format!("input {name}: {e}")))?;
        }
        self.request.infer().map_err(|e| err(&e))?;
        outputs
            .iter()
            .map(|name| {
                let t = self
                    .request
                    .get_tensor(name)
                    .map_err(|e| err(&format!("output {name}: {e}")))?;
                let shape: Vec<usize> = t
                    .get_shape()
                    .map_err(|e| err(&e))?
                    .get_dimensions()
                    .iter()
                    .map(|&d| d as usize)
                    .collect();
                let data = match t.get_element_type().map_err(|e| err(&e))? {
                    ElementType::F32 => t.get_data::<f32>().map_err(|e| err(&e))?.to_vec(),
                    ElementType::I64 => t
                        .get_data::<i64>()
                        .map_err(|e| err(&e))?
                        .iter()
                        .map(|&v| v as f32)
                        .collect(),
                    ElementType::I32 => t
                        .get_data::<i32>()
                        .map_err(|e| err(&e))?
                        .iter()
                        .map(|&v| v as f32)
                        .collect(),
                    other => {
                        return Err(OnnxError::BadOutput {
                            model: model.to_string(),
                            output: name.to_string(),
                            message: format!("element type {other} (expected f32 or an integer)"),
                        });
                    }
                };
                Ok((shape, data))
            })
            .collect()
    }
}

/// The CPU flags of the kernel (`/proc/cpuinfo`; empty elsewhere).
fn cpu_flags() -> &'static [String] {
    static FLAGS: OnceLock<Vec<String>> = OnceLock::new();
    FLAGS.get_or_init(|| {
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .find(|l| l.starts_with("flags"))
                    .map(|l| l.split_whitespace().skip(2).map(str::to_owned).collect())
            })
            .unwrap_or_default()
    })
}

/// Whether this CPU has AMX with bf16 tiles (what makes OpenVINO's bf16 fast).
pub fn cpu_has_amx_bf16() -> bool {
    cpu_flags().iter().any(|f| f == "amx_bf16")
}

/// Whether this CPU has bf16 arithmetic at all (AMX or AVX512-BF16): without it OpenVINO runs
/// f32 under the bf16 hint.
pub fn cpu_has_bf16() -> bool {
    cpu_has_amx_bf16() || cpu_flags().iter().any(|f| f == "avx512_bf16")
}
