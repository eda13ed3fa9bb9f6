//! DISK + LightGlue's default engine is OpenVINO bf16; a models folder without OpenVINO's
//! libraries runs it on ONNX Runtime f32 instead, while OpenVINO asked for by name stays an
//! error. (Its own test binary: OpenVINO's library is loaded once per process.)
use std::path::Path;

use ieve_agent::matching::{Matcher, MatcherKind, MatcherSpec, Precision, Runtime};
use ieve_agent::onnx::OnnxError;

#[test]
fn the_default_runs_onnxruntime_where_openvino_is_missing() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models");
    let dir = std::env::temp_dir().join(format!("ieve-no-openvino-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // The ONNX files and ONNX Runtime's library, not `openvino/`.
    for f in std::fs::read_dir(&models).unwrap() {
        let p = f.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if name.ends_with(".onnx") || name.starts_with("libonnxruntime") {
            std::os::unix::fs::symlink(&p, dir.join(&name)).unwrap();
        }
    }
    let default = MatcherSpec {
        models_dir: Some(dir.clone()),
        ..MatcherSpec::for_kind(MatcherKind::DiskLightglue)
    };
    assert_eq!(
        (default.runtime, default.precision),
        (Runtime::Openvino, Precision::Bf16)
    );
    let named = std::env::var_os("IEVE_OPENVINO_LIB").is_some();
    let m = Matcher::new(&default).unwrap_or_else(|e| panic!("{e}"));
    if named {
        // IEVE_OPENVINO_LIB names a library: nothing is missing.
        assert_eq!(m.spec().runtime, Runtime::Openvino);
    } else {
        assert_eq!(
            (m.spec().runtime, m.spec().precision),
            (Runtime::Onnxruntime, Precision::F32)
        );
        let rgb = vec![100u8; 96 * 128 * 3];
        let f = m.extract(&rgb, 96, 128).unwrap();
        assert!(f.len() <= 2048);
        let asked = MatcherSpec {
            runtime: Runtime::Openvino,
            precision: Precision::F32,
            ..default.clone()
        };
        let e = Matcher::new(&asked).unwrap_err();
        assert!(matches!(e, OnnxError::MissingOpenvino { .. }), "{e}");
        assert!(e.to_string().contains("setup-models.sh"), "{e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
