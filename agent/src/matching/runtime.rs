//! Finding and loading ONNX Runtime and the model files, with errors that name the setup step.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;

/// The command that exports the models and installs the runtime library.
pub const SETUP_COMMAND: &str = "./scripts/setup-models.sh";

/// Name of the runtime library that the setup step copies beside the models.
const LIBRARY: &str = "libonnxruntime.so";

#[derive(Debug, thiserror::Error)]
pub enum MatchError {
    #[error(
        "ONNX Runtime library not found at {path} (set ORT_DYLIB_PATH, or run {SETUP_COMMAND})"
    )]
    MissingRuntime { path: String },
    #[error("ONNX Runtime library {path} could not be loaded: {message}")]
    Runtime { path: String, message: String },
    #[error("model file {path} not found (run {SETUP_COMMAND})")]
    MissingModel { path: String },
    #[error("model {model}: {message}")]
    Ort { model: String, message: String },
    #[error("bad input: {0}")]
    BadInput(String),
}

/// Where the ONNX files are: `explicit`, else `IEVE_MODELS_DIR`, else the repository's
/// `assets/models/`.
pub fn models_dir(explicit: Option<&Path>) -> PathBuf {
    if let Some(p) = explicit {
        return p.to_path_buf();
    }
    if let Some(p) = std::env::var_os("IEVE_MODELS_DIR") {
        return PathBuf::from(p);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models")
}

/// The loaded runtime. A library that is missing is not remembered (a later call with the
/// right folder still works); one that fails to load is, since the process cannot retry it.
static RUNTIME: OnceLock<Result<ort::environment::Environment, String>> = OnceLock::new();
static LOADING: Mutex<()> = Mutex::new(());

/// Loads ONNX Runtime once per process (ORT_DYLIB_PATH, else the copy in `models`), before any
/// ort call, so that a missing library is an error and not a panic inside ort.
fn ensure_runtime(models: &Path) -> Result<&'static ort::environment::Environment, MatchError> {
    let _guard = LOADING.lock().unwrap_or_else(|p| p.into_inner());
    if RUNTIME.get().is_none() {
        let path = match std::env::var_os("ORT_DYLIB_PATH") {
            Some(p) => PathBuf::from(p),
            None => models.join(LIBRARY),
        };
        if !path.is_file() {
            return Err(MatchError::MissingRuntime {
                path: path.display().to_string(),
            });
        }
        let shown = path.display().to_string();
        let loaded = ort::init_from(&path)
            .map_err(|e| format!("{shown}: {e}"))
            .and_then(|b| {
                b.with_name("ieve")
                    .build()
                    .map_err(|e| format!("{shown}: {e}"))
            });
        let _ = RUNTIME.set(loaded);
    }
    match RUNTIME.get().expect("set above") {
        Ok(env) => Ok(env),
        Err(message) => Err(MatchError::Runtime {
            path: message.split(": ").next().unwrap_or_default().to_string(),
            message: message.clone(),
        }),
    }
}

/// A named f32 input: name, shape, data.
pub(crate) type Input<'a> = (&'a str, Vec<usize>, Vec<f32>);
/// An f32 output: shape, data.
pub(crate) type Output = (Vec<usize>, Vec<f32>);

/// One ONNX model, run by one caller at a time.
pub(crate) struct Model {
    pub name: String,
    session: Mutex<Session>,
}

impl Model {
    pub fn load(models: &Path, file: &str, threads: usize) -> Result<Model, MatchError> {
        let env = ensure_runtime(models)?;
        let path = models.join(file);
        if !path.is_file() {
            return Err(MatchError::MissingModel {
                path: path.display().to_string(),
            });
        }
        let name = file.to_string();
        let err = |e: &dyn std::fmt::Display| MatchError::Ort {
            model: path.display().to_string(),
            message: e.to_string(),
        };
        let session = Session::builder(env)
            .map_err(|e| err(&e))?
            .with_optimization_level(GraphOptimizationLevel::Level3)
            .map_err(|e| err(&e))?
            .with_intra_threads(threads.max(1))
            .map_err(|e| err(&e))?
            .with_inter_threads(1)
            .map_err(|e| err(&e))?
            // Threads that spin between calls starve the renderer and the other episodes'
            // threads on a small CPU.
            .with_intra_op_spinning(false)
            .map_err(|e| err(&e))?
            .commit_from_file(&path)
            .map_err(|e| err(&e))?;
        Ok(Model {
            name,
            session: Mutex::new(session),
        })
    }

    /// Runs the model on f32 inputs `(name, shape, data)`; returns the f32 outputs in order,
    /// each with its shape.
    pub fn run(&self, inputs: Vec<Input<'_>>, outputs: &[&str]) -> Result<Vec<Output>, MatchError> {
        let err = |e: &dyn std::fmt::Display| MatchError::Ort {
            model: self.name.clone(),
            message: e.to_string(),
        };
        let mut values = Vec::with_capacity(inputs.len());
        for (name, shape, data) in inputs {
            let t = ort::value::Tensor::from_array((shape, data)).map_err(|e| err(&e))?;
            values.push((name.to_string(), ort::value::DynValue::from(t)));
        }
        let mut session = self.session.lock().unwrap_or_else(|p| p.into_inner());
        let out = session.run(values).map_err(|e| err(&e))?;
        outputs
            .iter()
            .map(|name| {
                let v = out
                    .get(*name)
                    .ok_or_else(|| err(&format!("no output {name}")))?;
                let (shape, data) = v.try_extract_tensor::<f32>().map_err(|e| err(&e))?;
                let shape = shape.iter().map(|&d| d as usize).collect();
                Ok((shape, data.to_vec()))
            })
            .collect()
    }
}
