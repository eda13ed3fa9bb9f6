//! The one entry point to the inference runtimes, for the matcher and the `onnx` perception
//! backend: finding and loading the runtime library (ONNX Runtime through `ort` with
//! `load-dynamic`, from `ORT_DYLIB_PATH` or the models folder, its CUDA build where
//! `scripts/setup-gpu.sh` installed one; OpenVINO through [`crate::openvino`]) and the model
//! files, with errors that name the file and the setup step.
//! [`Engine`] says which runtime and precision run a model; [`Model`] hides which one it is.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::TensorElementType;
use serde::{Deserialize, Serialize};

/// The command that exports the models and installs the runtime library.
pub const SETUP_COMMAND: &str = "./scripts/setup-models.sh";

/// Name of the runtime library that the setup step copies beside the models.
const LIBRARY: &str = "libonnxruntime.so";

/// The opt-in command that installs ONNX Runtime's CUDA build.
pub const GPU_SETUP_COMMAND: &str = "./scripts/setup-gpu.sh";

/// Folder of the models folder holding ONNX Runtime's CUDA build (and `cuda/`, the CUDA and
/// cuDNN libraries its CUDA provider loads), written by [`GPU_SETUP_COMMAND`].
const GPU_FOLDER: &str = "onnxruntime-gpu";

/// The CUDA provider's library, which ONNX Runtime looks for beside itself.
const CUDA_PROVIDER: &str = "libonnxruntime_providers_cuda.so";

#[derive(Debug, thiserror::Error)]
pub enum OnnxError {
    #[error(
        "ONNX Runtime library not found at {path} (set ORT_DYLIB_PATH, or run {SETUP_COMMAND})"
    )]
    MissingRuntime { path: String },
    #[error("ONNX Runtime library {path} could not be loaded: {message}")]
    Runtime { path: String, message: String },
    #[error(
        "ONNX Runtime's CUDA provider not found: {path} is missing (run {GPU_SETUP_COMMAND}, or set ORT_DYLIB_PATH to a CUDA build)"
    )]
    MissingCuda { path: String },
    #[error("ONNX Runtime's CUDA provider: {message}")]
    Cuda { message: String },
    #[error("OpenVINO library not found at {path} (set IEVE_OPENVINO_LIB, or run {SETUP_COMMAND})")]
    MissingOpenvino { path: String },
    #[error("OpenVINO: {message}")]
    OpenvinoRuntime { message: String },
    #[error("{0}")]
    BadEngine(String),
    #[error("model file {path} not found (run {SETUP_COMMAND})")]
    MissingModel { path: String },
    #[error("model {model}: {message}")]
    Ort { model: String, message: String },
    #[error("model {model}, output {output}: {message}")]
    BadOutput {
        model: String,
        output: String,
        message: String,
    },
    /// A user's file (a segmentation model, a class map) that is missing or malformed.
    #[error("{path}: {message}")]
    File { path: String, message: String },
    #[error("bad input: {0}")]
    BadInput(String),
}

/// Closed set of inference runtimes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Runtime {
    /// ONNX Runtime's CPU provider (f32 only).
    #[default]
    Onnxruntime,
    /// ONNX Runtime's CUDA provider on the first NVIDIA GPU (f32; the CUDA build of
    /// [`GPU_SETUP_COMMAND`]).
    OnnxruntimeCuda,
    /// OpenVINO's CPU plugin (f32, or bf16 on AMX).
    Openvino,
}

impl Runtime {
    pub const ALL: [Runtime; 3] = [
        Runtime::Onnxruntime,
        Runtime::OnnxruntimeCuda,
        Runtime::Openvino,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Runtime::Onnxruntime => "onnxruntime",
            Runtime::OnnxruntimeCuda => "onnxruntime-cuda",
            Runtime::Openvino => "openvino",
        }
    }

    /// Whether it runs on a GPU (and so needs one, and a set-up of its own).
    pub fn is_gpu(self) -> bool {
        self == Runtime::OnnxruntimeCuda
    }
}

/// Closed set of arithmetic precisions of a runtime's kernels (inputs and outputs stay f32).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    #[default]
    F32,
    /// bfloat16 (8-bit mantissa) matrix products and convolutions, f32 accumulation: AMX or
    /// AVX512-BF16; OpenVINO only.
    Bf16,
}

impl Precision {
    pub const ALL: [Precision; 2] = [Precision::F32, Precision::Bf16];
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::Bf16 => "bf16",
        }
    }
}

impl std::fmt::Display for Runtime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Which runtime runs a model, at which precision, on how many threads (plain data).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Engine {
    pub runtime: Runtime,
    pub precision: Precision,
    /// Intra-op threads per call.
    pub threads: usize,
}

impl Engine {
    /// ONNX Runtime, f32.
    pub fn onnxruntime(threads: usize) -> Engine {
        Engine {
            runtime: Runtime::Onnxruntime,
            precision: Precision::F32,
            threads,
        }
    }

    /// The engine this CPU runs: bf16 needs AMX or AVX512-BF16 (without them OpenVINO would run
    /// f32 under the bf16 hint, slower than ONNX Runtime's f32), so it falls back to ONNX
    /// Runtime f32 there. The reason is returned when it fell back.
    pub fn for_this_cpu(self) -> (Engine, Option<String>) {
        match self.precision {
            Precision::Bf16 if !crate::openvino::cpu_has_bf16() => (
                Engine::onnxruntime(self.threads),
                Some(format!(
                    "{} {} asked for, but this CPU has neither AMX nor AVX512-BF16",
                    self.runtime, self.precision
                )),
            ),
            _ => (self, None),
        }
    }

    /// Checks that the runtime has the precision.
    pub fn validate(&self) -> Result<(), String> {
        match (self.runtime, self.precision) {
            (Runtime::Onnxruntime | Runtime::OnnxruntimeCuda, Precision::Bf16) => Err(format!(
                "precision = {}: runtime {} runs f32 only (use runtime = openvino)",
                self.precision, self.runtime
            )),
            _ => Ok(()),
        }
    }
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

/// The loaded runtime and the file it came from. A library that is missing is not remembered
/// (a later call with the right folder still works); one that fails to load is, since the
/// process cannot retry it.
static RUNTIME: OnceLock<Result<(ort::environment::Environment, PathBuf), String>> =
    OnceLock::new();
static LOADING: Mutex<()> = Mutex::new(());

/// The ONNX Runtime library a process loads: `ORT_DYLIB_PATH`; else the CUDA build in
/// `models/onnxruntime-gpu/` where [`GPU_SETUP_COMMAND`] installed one (a process loads one
/// ONNX Runtime, and the CUDA build's CPU provider is the CPU build's); else the CPU build in
/// `models`.
fn runtime_library(models: &Path) -> PathBuf {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH") {
        return PathBuf::from(p);
    }
    let gpu = models.join(GPU_FOLDER).join(LIBRARY);
    if gpu.is_file() {
        return gpu;
    }
    models.join(LIBRARY)
}

/// Loads ONNX Runtime once per process ([`runtime_library`]), before any ort call, so that a
/// missing library is an error and not a panic inside ort; returns it with the file it came
/// from.
fn ensure_runtime(
    models: &Path,
) -> Result<&'static (ort::environment::Environment, PathBuf), OnnxError> {
    let _guard = LOADING.lock().unwrap_or_else(|p| p.into_inner());
    if RUNTIME.get().is_none() {
        let path = runtime_library(models);
        if !path.is_file() {
            return Err(OnnxError::MissingRuntime {
                path: path.display().to_string(),
            });
        }
        let shown = path.display().to_string();
        check_library(&path)
            .and_then(|()| check_recorded_sha256(&path))
            .map_err(|message| OnnxError::Runtime {
                path: shown.clone(),
                message: format!(
                    "{message} (a damaged or truncated copy: run {SETUP_COMMAND} again)"
                ),
            })?;
        let loaded = ort::init_from(&path)
            .map_err(|e| format!("{shown}: {e}"))
            .and_then(|b| {
                b.with_name("ieve")
                    .build()
                    .map_err(|e| format!("{shown}: {e}"))
            })
            .map(|env| (env, path.clone()));
        let _ = RUNTIME.set(loaded);
    }
    match RUNTIME.get().expect("set above") {
        Ok(loaded) => Ok(loaded),
        Err(message) => Err(OnnxError::Runtime {
            path: message.split(": ").next().unwrap_or_default().to_string(),
            message: message.clone(),
        }),
    }
}

/// Makes ONNX Runtime's CUDA provider loadable, once per process: the loaded ONNX Runtime must
/// have the provider beside it, and the CUDA and cuDNN libraries the GPU set-up unpacked into
/// `cuda/` beside it are loaded first, so that the provider finds them without
/// `LD_LIBRARY_PATH` (a CUDA build named by `ORT_DYLIB_PATH` without `cuda/` uses the system's).
fn ensure_cuda(models: &Path) -> Result<(), OnnxError> {
    static PRELOADED: OnceLock<Result<(), String>> = OnceLock::new();
    let (_, library) = ensure_runtime(models)?;
    let dir = library.parent().unwrap_or(Path::new("."));
    if !dir.join(CUDA_PROVIDER).is_file() {
        // Where the set-up puts it, unless the user named a library of their own.
        let expected = match std::env::var_os("ORT_DYLIB_PATH") {
            Some(_) => dir.join(CUDA_PROVIDER),
            None => models.join(GPU_FOLDER).join(CUDA_PROVIDER),
        };
        return Err(OnnxError::MissingCuda {
            path: expected.display().to_string(),
        });
    }
    let cuda = dir.join("cuda");
    PRELOADED
        .get_or_init(|| {
            if !cuda.is_dir() {
                return Ok(());
            }
            ort::ep::cuda::preload_dylibs(Some(&cuda), Some(&cuda))
                .map_err(|e| format!("{}: {e} (run {GPU_SETUP_COMMAND} again)", cuda.display()))
        })
        .clone()
        .map_err(|message| OnnxError::Cuda { message })
}

/// Checks `path` against the SHA-256 the set-up recorded beside it (`.sha256` in its folder,
/// `sha256sum` format), when that file lists it: a library replaced or corrupted after the
/// set-up is refused before it is loaded. A library without a record (`ORT_DYLIB_PATH`
/// elsewhere) is not checked.
fn check_recorded_sha256(path: &Path) -> Result<(), String> {
    use sha2::Digest;
    let (Some(dir), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else {
        return Ok(());
    };
    let Ok(list) = std::fs::read_to_string(dir.join(".sha256")) else {
        return Ok(());
    };
    let Some(want) = list.lines().find_map(|l| {
        let (hash, file) = l.split_once(char::is_whitespace)?;
        (file.trim_start().trim_start_matches('*') == name).then(|| hash.to_ascii_lowercase())
    }) else {
        return Ok(());
    };
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let got: String = sha2::Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    if got != want {
        return Err(format!(
            "SHA-256 {got} differs from the set-up's record {want} ({})",
            dir.join(".sha256").display()
        ));
    }
    Ok(())
}

/// Checks that `path` is a whole ELF shared library before `dlopen` maps it: a truncated copy
/// (a set-up interrupted while copying) maps fine and then dies of SIGBUS on the first page
/// past its end. Checks the ELF header and that the program and section header tables and every
/// loadable segment lie inside the file. Only on 64-bit little-endian Linux (elsewhere `Ok`).
fn check_library(path: &Path) -> Result<(), String> {
    use std::io::{Read, Seek, SeekFrom};
    if !(cfg!(target_os = "linux")
        && cfg!(target_endian = "little")
        && cfg!(target_pointer_width = "64"))
    {
        return Ok(());
    }
    let mut file = std::fs::File::open(path).map_err(|e| format!("cannot open: {e}"))?;
    let len = file
        .metadata()
        .map_err(|e| format!("cannot stat: {e}"))?
        .len();
    let mut header = [0u8; 64];
    file.read_exact(&mut header)
        .map_err(|_| format!("{len} bytes: too short for an ELF header"))?;
    if header[..4] != *b"\x7fELF" || header[4] != 2 || header[5] != 1 {
        return Err("not a 64-bit little-endian ELF file".into());
    }
    let u16_at = |b: &[u8], i: usize| u64::from(u16::from_le_bytes([b[i], b[i + 1]]));
    let u64_at = |b: &[u8], i: usize| u64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
    let within = |what: &str, offset: u64, size: u64| match offset.checked_add(size) {
        Some(end) if end <= len => Ok(()),
        _ => Err(format!(
            "{what} at bytes {offset}..+{size} lies past the end of the file ({len} bytes)"
        )),
    };
    let (ph_off, ph_size, ph_num) = (
        u64_at(&header, 0x20),
        u16_at(&header, 0x36),
        u16_at(&header, 0x38),
    );
    let (sh_off, sh_size, sh_num) = (
        u64_at(&header, 0x28),
        u16_at(&header, 0x3A),
        u16_at(&header, 0x3C),
    );
    within("the program header table", ph_off, ph_size * ph_num)?;
    within("the section header table", sh_off, sh_size * sh_num)?;
    if ph_size < 56 {
        return Err(format!("program headers of {ph_size} bytes (expected 56)"));
    }
    let mut table = vec![0u8; (ph_size * ph_num) as usize];
    file.seek(SeekFrom::Start(ph_off))
        .and_then(|_| file.read_exact(&mut table))
        .map_err(|e| format!("cannot read the program headers: {e}"))?;
    for (i, ph) in table.chunks_exact(ph_size as usize).enumerate() {
        const PT_LOAD: u32 = 1;
        if u32::from_le_bytes(ph[..4].try_into().expect("4 bytes")) == PT_LOAD {
            within(
                &format!("loadable segment {i}"),
                u64_at(ph, 0x08),
                u64_at(ph, 0x20),
            )?;
        }
    }
    Ok(())
}

/// A named f32 input: name, shape, data.
pub(crate) type Input<'a> = (&'a str, Vec<usize>, Vec<f32>);
/// An output as f32: shape, data.
pub(crate) type Output = (Vec<usize>, Vec<f32>);

/// One ONNX model, run by one caller at a time.
pub(crate) struct Model {
    pub name: String,
    session: Backend,
}

enum Backend {
    Ort(Mutex<Session>),
    Openvino(Mutex<crate::openvino::Session>),
}

/// Loads the models of one [`Engine`] (for OpenVINO, they share one core).
pub(crate) struct Loader {
    runtime_dir: PathBuf,
    engine: Engine,
    openvino: Option<crate::openvino::Loader>,
}

impl Loader {
    /// Loads the engine's runtime library from `runtime_dir` (unless `ORT_DYLIB_PATH` or
    /// `IEVE_OPENVINO_LIB` names it).
    pub fn new(runtime_dir: &Path, engine: Engine) -> Result<Loader, OnnxError> {
        engine.validate().map_err(OnnxError::BadEngine)?;
        let openvino = match engine.runtime {
            Runtime::Onnxruntime => {
                ensure_runtime(runtime_dir)?;
                None
            }
            Runtime::OnnxruntimeCuda => {
                ensure_cuda(runtime_dir)?;
                None
            }
            Runtime::Openvino => Some(crate::openvino::Loader::new(
                runtime_dir,
                engine.precision,
                engine.threads,
            )?),
        };
        Ok(Loader {
            runtime_dir: runtime_dir.to_path_buf(),
            engine,
            openvino,
        })
    }

    /// Loads the model at `path`.
    pub fn load(&mut self, path: &Path) -> Result<Model, OnnxError> {
        if !path.is_file() {
            return Err(OnnxError::MissingModel {
                path: path.display().to_string(),
            });
        }
        match &mut self.openvino {
            None => Model::load_on(
                &self.runtime_dir,
                path,
                self.engine.threads,
                self.engine.runtime.is_gpu(),
            ),
            Some(ov) => Ok(Model {
                name: file_name(path),
                session: Backend::Openvino(Mutex::new(ov.load(path)?)),
            }),
        }
    }
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    )
}

impl Model {
    /// Loads the model at `path` into ONNX Runtime (f32), the runtime library from
    /// `runtime_dir` (unless `ORT_DYLIB_PATH` names it). Load errors name the path, later ones
    /// the file name.
    pub fn load(runtime_dir: &Path, path: &Path, threads: usize) -> Result<Model, OnnxError> {
        Model::load_on(runtime_dir, path, threads, false)
    }

    /// [`Model::load`], on ONNX Runtime's CUDA provider (GPU 0) when `cuda`: a provider that
    /// cannot start (no GPU, no driver) is an error, not a silent CPU run.
    fn load_on(
        runtime_dir: &Path,
        path: &Path,
        threads: usize,
        cuda: bool,
    ) -> Result<Model, OnnxError> {
        let (env, _) = ensure_runtime(runtime_dir)?;
        if !path.is_file() {
            return Err(OnnxError::MissingModel {
                path: path.display().to_string(),
            });
        }
        let name = file_name(path);
        let err = |e: &dyn std::fmt::Display| OnnxError::Ort {
            model: path.display().to_string(),
            message: e.to_string(),
        };
        let mut builder = Session::builder(env).map_err(|e| err(&e))?;
        if cuda {
            builder = builder
                .with_execution_providers([ort::ep::CUDA::default()
                    .with_device_id(0)
                    .build()
                    .error_on_failure()])
                .map_err(|e| OnnxError::Cuda {
                    message: format!("{}: {e}", path.display()),
                })?;
        }
        let session = builder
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
            // Attention probabilities underflow into subnormals, which cost x86 cores ~100
            // cycles per operation: flushing them to zero makes LightGlue's layers ~3× faster
            // (denormals are below 1.2e-38; matches are unchanged, see the reference tests).
            .with_flush_to_zero()
            .map_err(|e| err(&e))?
            .commit_from_file(path)
            .map_err(|e| err(&e))?;
        Ok(Model {
            name,
            session: Backend::Ort(Mutex::new(session)),
        })
    }

    /// Checks that the model declares these inputs and outputs; the error lists the ones it has.
    pub fn check_names(&self, inputs: &[&str], outputs: &[&str]) -> Result<(), OnnxError> {
        let (have_in, have_out): (Vec<String>, Vec<String>) = match &self.session {
            Backend::Ort(s) => {
                let s = s.lock().unwrap_or_else(|p| p.into_inner());
                let names =
                    |v: &[ort::value::Outlet]| v.iter().map(|o| o.name().to_string()).collect();
                (names(s.inputs()), names(s.outputs()))
            }
            Backend::Openvino(s) => {
                let s = s.lock().unwrap_or_else(|p| p.into_inner());
                (s.inputs.clone(), s.outputs.clone())
            }
        };
        for (kind, want, have) in [("input", inputs, have_in), ("output", outputs, have_out)] {
            let names: Vec<&str> = have.iter().map(String::as_str).collect();
            if let Some(missing) = want.iter().find(|w| !names.contains(w)) {
                return Err(OnnxError::Ort {
                    model: self.name.clone(),
                    message: format!("no {kind} {missing:?} (it has {names:?})"),
                });
            }
        }
        Ok(())
    }

    /// Runs the model on f32 inputs `(name, shape, data)`; returns the outputs in order, each
    /// with its shape, as f32 (int64 outputs, such as class labels, are converted: exact below
    /// 2^24).
    pub fn run(&self, inputs: Vec<Input<'_>>, outputs: &[&str]) -> Result<Vec<Output>, OnnxError> {
        let session = match &self.session {
            Backend::Ort(s) => s,
            Backend::Openvino(s) => {
                let mut s = s.lock().unwrap_or_else(|p| p.into_inner());
                return s.run(&self.name, inputs, outputs);
            }
        };
        let err = |e: &dyn std::fmt::Display| OnnxError::Ort {
            model: self.name.clone(),
            message: e.to_string(),
        };
        let mut values = Vec::with_capacity(inputs.len());
        for (name, shape, data) in inputs {
            let t = ort::value::Tensor::from_array((shape, data)).map_err(|e| err(&e))?;
            values.push((name.to_string(), ort::value::DynValue::from(t)));
        }
        let mut session = session.lock().unwrap_or_else(|p| p.into_inner());
        // ORT flushes subnormals on its pool threads; the calling thread does its share of the
        // work too, so it gets the same flags for the call.
        let out = {
            let _ftz = FlushToZero::set();
            session.run(values).map_err(|e| err(&e))?
        };
        outputs
            .iter()
            .map(|name| {
                let v = out
                    .get(*name)
                    .ok_or_else(|| err(&format!("no output {name}")))?;
                let (shape, data) = match v.dtype().tensor_type() {
                    Some(TensorElementType::Int64) => {
                        let (shape, data) = v.try_extract_tensor::<i64>().map_err(|e| err(&e))?;
                        (shape, data.iter().map(|&l| l as f32).collect())
                    }
                    _ => {
                        let (shape, data) = v.try_extract_tensor::<f32>().map_err(|e| err(&e))?;
                        (shape, data.to_vec())
                    }
                };
                let shape = shape.iter().map(|&d| d as usize).collect();
                Ok((shape, data))
            })
            .collect()
    }
}

/// Sets the flush-to-zero and denormals-are-zero flags of the current thread while alive and
/// restores the previous flags on drop (x86-64; elsewhere a no-op).
struct FlushToZero {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

impl FlushToZero {
    #[expect(
        deprecated,
        reason = "_mm_getcsr/_mm_setcsr: the documented way to reach MXCSR"
    )]
    fn set() -> FlushToZero {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
            const FTZ: u32 = 1 << 15;
            const DAZ: u32 = 1 << 6;
            // SAFETY: SSE is part of x86-64; only the denormal flags change.
            let saved = unsafe { _mm_getcsr() };
            unsafe { _mm_setcsr(saved | FTZ | DAZ) };
            FlushToZero { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        FlushToZero {}
    }
}

impl Drop for FlushToZero {
    #[expect(deprecated, reason = "_mm_setcsr: the documented way to reach MXCSR")]
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: restores the flags read in `set`.
        unsafe {
            std::arch::x86_64::_mm_setcsr(self.saved)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_runtime_library_is_refused_before_loading() {
        // Any ELF file does: this test binary.
        let exe = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        let dir = std::env::temp_dir().join(format!("ieve-onnx-lib-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let lib = dir.join(LIBRARY);
        std::fs::write(&lib, &exe).unwrap();
        check_library(&lib).unwrap();
        for (bytes, expected) in [
            (&exe[..exe.len() / 2], "past the end of the file"),
            (&exe[..exe.len() / 10 * 9], "past the end of the file"),
            (&exe[..40], "too short for an ELF header"),
            (
                &b"not a library, just text, long enough for a header......................"[..],
                "not a 64-bit",
            ),
        ] {
            std::fs::write(&lib, bytes).unwrap();
            let e = check_library(&lib).unwrap_err();
            assert!(e.contains(expected), "{} bytes: {e}", bytes.len());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn runtime_library_that_differs_from_the_setup_record_is_refused() {
        let dir = std::env::temp_dir().join(format!("ieve-onnx-sha-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let lib = dir.join(LIBRARY);
        std::fs::write(&lib, b"abc").unwrap();
        // No record: not checked.
        check_recorded_sha256(&lib).unwrap();
        // sha256("abc"), as `sha256sum` writes it.
        let abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
        std::fs::write(
            dir.join(".sha256"),
            format!("{abc}  other.onnx\n{abc}  {LIBRARY}\n"),
        )
        .unwrap();
        check_recorded_sha256(&lib).unwrap();
        std::fs::write(&lib, b"abd").unwrap();
        let e = check_recorded_sha256(&lib).unwrap_err();
        assert!(
            e.contains("differs from the set-up's record") && e.contains(abc),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
