//! Which ONNX implementation runs the networks, chosen once per process: ort takes its API
//! once and never again (BUILD-NOTES.md), so a second backend cannot follow the first.

use data_schema::DataError;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Which ONNX implementation runs the networks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// tract, in pure Rust, compiled in: nothing to install. The default.
    #[default]
    Tract,
    /// ONNX Runtime, loaded at run time from the library `ORT_DYLIB_PATH` names (PyPI's
    /// `onnxruntime` wheel ships one: `site-packages/onnxruntime/capi/libonnxruntime.so.1.NN.0`).
    OnnxRuntime,
}

impl Backend {
    /// `tract` or `onnxruntime`.
    pub fn parse(text: &str) -> Option<Backend> {
        match text {
            "tract" => Some(Backend::Tract),
            "onnxruntime" => Some(Backend::OnnxRuntime),
            _ => None,
        }
    }

    /// Its name, as [`Backend::parse`] reads it.
    pub fn as_str(self) -> &'static str {
        match self {
            Backend::Tract => "tract",
            Backend::OnnxRuntime => "onnxruntime",
        }
    }
}

/// The process's one ort environment and the backend behind it: ort takes its API once per
/// process and never again (BUILD-NOTES.md), so a second backend cannot follow the first.
static ENVIRONMENT: OnceLock<Result<(Backend, ort::environment::Environment), String>> =
    OnceLock::new();

/// The environment for `backend`, made on first use.
pub(crate) fn environment(
    backend: Backend,
) -> Result<&'static ort::environment::Environment, DataError> {
    let made = ENVIRONMENT.get_or_init(|| {
        install_api(backend)?;
        ort::init()
            .build()
            .map(|env| (backend, env))
            .map_err(|e| format!("cannot start the ONNX environment: {e}"))
    });
    match made {
        Ok((b, env)) if *b == backend => Ok(env),
        Ok((b, _)) => Err(DataError::invalid(
            Path::new(backend.as_str()),
            format!(
                "this process already runs networks on {}; one backend per process",
                b.as_str()
            ),
        )),
        Err(message) => Err(DataError::invalid(
            Path::new(backend.as_str()),
            message.clone(),
        )),
    }
}

/// Hands ort the API of `backend`. For ONNX Runtime the library is opened here and kept for
/// the process: with `alternative-backend` on, ort never installs a loaded library's API by
/// itself (BUILD-NOTES.md, "tract and ONNX Runtime in one binary").
fn install_api(backend: Backend) -> Result<(), String> {
    let api = match backend {
        Backend::Tract => ort_tract::api(),
        Backend::OnnxRuntime => {
            let path = std::env::var_os("ORT_DYLIB_PATH")
                .filter(|p| !p.is_empty())
                .ok_or(
                    "ONNX Runtime needs ORT_DYLIB_PATH: the path of libonnxruntime.so.1.NN.0 \
                 (`pip install onnxruntime` puts it in site-packages/onnxruntime/capi/)",
                )?;
            let path = PathBuf::from(path);
            // SAFETY: loading a shared library runs its initialisers; the user named it as
            // ONNX Runtime, and it stays loaded for the rest of the process.
            let library = unsafe { libloading::Library::new(&path) }
                .map_err(|e| format!("ORT_DYLIB_PATH={}: cannot load it: {e}", path.display()))?;
            let library: &'static libloading::Library = Box::leak(Box::new(library));
            // SAFETY: `OrtGetApiBase` has this signature in every ONNX Runtime release.
            let get_base = unsafe {
                library
                    .get::<unsafe extern "C" fn() -> *const ort::sys::OrtApiBase>(b"OrtGetApiBase")
            }
            .map_err(|_| {
                format!(
                    "ORT_DYLIB_PATH={}: not ONNX Runtime (no OrtGetApiBase)",
                    path.display()
                )
            })?;
            // SAFETY: the base and the API it returns live as long as the library, which is
            // never unloaded; the API is checked for null before it is read.
            unsafe {
                let base = get_base();
                if base.is_null() {
                    return Err(format!("ORT_DYLIB_PATH={}: no API base", path.display()));
                }
                let api = ((*base).GetApi)(ort::sys::ORT_API_VERSION);
                if api.is_null() {
                    return Err(format!(
                        "ORT_DYLIB_PATH={}: this ONNX Runtime does not offer API version {} \
                         (ONNX Runtime 1.{} or newer is needed)",
                        path.display(),
                        ort::sys::ORT_API_VERSION,
                        ort::sys::ORT_API_VERSION
                    ));
                }
                std::ptr::read(api)
            }
        }
    };
    ort::set_api(api);
    Ok(())
}
