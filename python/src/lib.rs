//! `granpack._granpack`: the Python face of the granpack engine.
//!
//! Frames borrow their NumPy arrays (positions (N, 3) and radii (N,), float64, C order) without
//! copying them; results are NumPy arrays that own the Rust buffers they were computed into.
//! Long work runs with the GIL released, on a pool of `threads` workers, and stops between
//! stages when Ctrl-C is pressed.

mod load;
mod study;

use granpack::analysis::batch::{analyse_files as batch_analyse, BatchError, BatchOptions};
use granpack::analysis::contacts::ContactSettings;
use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::lone::{contacts_of, rdf_of};
use granpack::analysis::rdf::{Bins, Rdf, RdfSettings};
use granpack::analysis::settings::AnalysisSettings;
use granpack::analysis::steinhardt::{NeighbourRule, SteinhardtSettings};
use granpack::analysis::Length;
use granpack::buffer::Buffer;
use granpack::io::dump::count_frames;
use granpack::io::{DumpReader, FrameSelection, ReadOptions};
use granpack::results::schema;
use granpack::{Frame, SimBox};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// How Python names a setting in a library message: its keyword argument (`rmax`,
/// `fast=0.05`), the spelling of every function here.
fn keyword(setting: granpack::setting::Setting, value: Option<&str>) -> String {
    match value {
        Some(v) => format!("{}={v}", setting.key()),
        None => format!("{}=", setting.key()),
    }
}

/// `text` with the library's setting marks written as keyword arguments.
pub(crate) fn spelled(text: impl std::fmt::Display) -> String {
    granpack::setting::spell(&text.to_string(), keyword)
}

pyo3::create_exception!(
    _granpack,
    DumpError,
    pyo3::exceptions::PyValueError,
    "A file granpack cannot read: `.file` names it, `.line` is the line (0 when no line applies, e.g. binary formats, whose message gives the byte offset), and the message is the command line's."
);

pyo3::create_exception!(
    _granpack,
    AnalysisError,
    pyo3::exceptions::PyValueError,
    "A frame the analyses refuse (e.g. r_max beyond a walled box, overflowing sizes)."
);

pyo3::create_exception!(
    _granpack,
    GranpackWarning,
    pyo3::exceptions::PyUserWarning,
    "What granpack says about the numbers (an unevenly filled box, a g(r) tail away from 1, a regime the simulator left, ...): each warning the command line prints on stderr, issued through Python's warnings module."
);

/// Issues each message once as a [`GranpackWarning`] (the command line prints it once per
/// run, not once per frame); an error only when a warnings filter turns it into one.
pub(crate) fn warn_all<'a>(
    py: Python<'_>,
    messages: impl IntoIterator<Item = &'a str>,
) -> PyResult<()> {
    let category = py.get_type::<GranpackWarning>();
    let mut seen = std::collections::BTreeSet::new();
    for m in messages {
        let m = spelled(m);
        if seen.insert(m.clone()) {
            let text = std::ffi::CString::new(m.replace('\0', " ")).expect("no NUL left");
            PyErr::warn(py, &category, &text, 1)?;
        }
    }
    Ok(())
}

/// The warnings of a frame's analysis, as the command line words them.
pub(crate) fn analysis_warnings(a: &FrameAnalysis) -> Vec<String> {
    let mut out = a.warnings.clone();
    if a.info.coincident_pairs > 0 {
        out.push(format!(
            "{} pairs of particles at distance 0 (their bonds are left out of the bond order)",
            a.info.coincident_pairs
        ));
    }
    out
}

pub(crate) fn dump_error(py: Python<'_>, e: &granpack::io::DumpError) -> PyErr {
    let err = DumpError::new_err(spelled(e));
    let v = err.value(py);
    let _ = v.setattr("file", &e.file);
    let _ = v.setattr("line", e.line);
    err
}

/// A refused frame. (A cancelled analysis never gets here: `interruptible` raises the
/// KeyboardInterrupt that cancelled it.)
pub(crate) fn analysis_error(message: impl std::fmt::Display) -> PyErr {
    AnalysisError::new_err(spelled(message))
}

/// Runs `work` on a pool of `threads` workers (all cores when None) with the GIL released,
/// checking for Ctrl-C every 50 ms; on Ctrl-C the flag handed to `work` and the process-wide
/// stop request ([`granpack::cancel`]) are raised, the work stops within a chunk of its
/// current stage, and KeyboardInterrupt is raised (a Ctrl-C stops every analysis the process
/// runs at that moment, as it is addressed to the process).
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    work: impl FnOnce(&AtomicBool) -> T + Send,
) -> PyResult<T> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads must be at least 1"));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(spelled(format!("cannot start threads: {e}"))))?;
    let cancel = AtomicBool::new(false);
    std::thread::scope(|s| {
        let (tx, mut rx) = std::sync::mpsc::channel();
        let cancel_ref = &cancel;
        let pool_ref = &pool;
        s.spawn(move || {
            let out = pool_ref.install(|| work(cancel_ref));
            let _ = tx.send(out);
        });
        loop {
            let (got, back) = py.detach(move || {
                let got = rx.recv_timeout(Duration::from_millis(50));
                (got, rx)
            });
            rx = back;
            match got {
                Ok(v) => return Ok(v),
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err("granpack worker thread panicked"))
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        cancel.store(true, Ordering::Relaxed);
                        // The kernels poll the process-wide request between chunks: the work
                        // stops within milliseconds, not at the end of its stage.
                        granpack::cancel::request_stop();
                        let _ = py.detach(move || rx.recv());
                        granpack::cancel::clear_stop();
                        return Err(e);
                    }
                }
            }
        }
    })
}

/// Keeps a NumPy array alive while a Rust buffer borrows its memory.
struct Keep(#[allow(dead_code)] Py<PyAny>);

/// Moves a Vec of points into a (N, 3) NumPy array without copying.
pub(crate) fn points_array<'py>(
    py: Python<'py>,
    v: Vec<[f64; 3]>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = v.len();
    let mut v = std::mem::ManuallyDrop::new(v);
    // SAFETY: [f64; 3] and f64 have the same alignment and [f64; 3] is three f64s, so the
    // allocation of `cap` points is the allocation of 3·cap floats.
    let flat = unsafe { Vec::from_raw_parts(v.as_mut_ptr() as *mut f64, n * 3, v.capacity() * 3) };
    flat.into_pyarray(py).reshape([n, 3])
}

fn numpy<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyModule>> {
    py.import("numpy")
}

/// The array as float64 in C order: the same object when it already is, else one converted copy.
fn as_f64_array<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let np = numpy(obj.py())?;
    let kw = PyDict::new(obj.py());
    kw.set_item("dtype", "float64")?;
    np.call_method("ascontiguousarray", (obj,), Some(&kw))
}

fn length(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Length> {
    let text: String = match obj.extract::<f64>() {
        Ok(v) => format!("{v:e}"),
        Err(_) => obj.extract::<String>().map_err(|_| {
            PyValueError::new_err(format!(
                "{what}: expected a length, a number in file units or a string such as \"1.2d\""
            ))
        })?,
    };
    text.parse::<Length>()
        .map_err(|e| PyValueError::new_err(spelled(format!("{what}: {e}"))))
}

/// The optional analyses of the keyword arguments (`region`, `voronoi`, `rattlers`).
#[derive(Default)]
struct Extras {
    region: Option<String>,
    /// `centres`, `centres_seed` as `--centres`, `--centres-seed`.
    centres: Option<String>,
    /// `fast` as `--fast`.
    fast: Option<f64>,
    centres_seed: u64,
    /// `sweep_precision` as `--sweep-precision` (f64, f32, f32-exact).
    sweep_precision: Option<String>,
    /// `edge` as `--edge` (isotropic, guard).
    edge: Option<String>,
    /// `walls` as `--wall`, one string each (`["z=lo", "cylinder:z,5,5,4.5"]`).
    walls: Vec<String>,
    /// `profile`, `profile_range` as `--profile`, `--profile-range` (`"z:0.25d"`, `"0,7d"`).
    profile: Option<String>,
    profile_range: Option<String>,
    voronoi: bool,
    /// The reach of a surface cell, as `length` reads it.
    surface_reach: Option<Length>,
    rattlers: Option<u32>,
    fabric: bool,
    /// `rdf_variable`, `xi_max`, `dxi`, `size_classes` as the CLI's flags of those names.
    xi: XiArgs,
}

#[derive(Default)]
struct XiArgs {
    rdf_variable: Option<String>,
    xi_max: Option<f64>,
    dxi: Option<f64>,
    size_classes: Option<String>,
}

impl XiArgs {
    /// The frames that get g(ξ), and its settings, as the CLI's flags give them.
    fn settings(self) -> PyResult<granpack::analysis::settings::XiFrames> {
        use granpack::analysis::settings::RdfVariable;
        use granpack::analysis::xi::{SizeClasses, XiSettings};
        let variable = match self.rdf_variable.as_deref() {
            None => RdfVariable::Auto,
            Some(v) => v
                .parse::<RdfVariable>()
                .map_err(|e| PyValueError::new_err(spelled(format!("rdf_variable: {e}"))))?,
        };
        let d = XiSettings::default();
        let xi =
            XiSettings {
                xi_max: self.xi_max.unwrap_or(d.xi_max),
                dxi: self.dxi.unwrap_or(d.dxi),
                classes: match self.size_classes {
                    Some(c) => Some(c.parse::<SizeClasses>().map_err(|e| {
                        PyValueError::new_err(spelled(format!("size_classes: {e}")))
                    })?),
                    None => None,
                },
            };
        Ok(variable.xi_frames(xi))
    }
}

/// The keyword arguments of every analysis entry point (`analyse`, and `analyse_many` through
/// `analyse_files`): one declaration and one parser ([`analysis_options`], which holds the defaults),
/// so that the entry points take the same options. Each is the command line's flag of that
/// name (`rmax` is `--rmax`, `centres_seed` is `--centres-seed`).
const ANALYSIS_KEYWORDS: &[&str] = &[
    "rmax",
    "dr",
    "bins",
    "neighbours",
    "l",
    "w",
    "contact_tolerance",
    "region",
    "voronoi",
    "surface_reach",
    "rattlers",
    "fabric",
    "rdf_variable",
    "xi_max",
    "dxi",
    "size_classes",
    "centres",
    "centres_seed",
    "fast",
    "sweep_precision",
    "edge",
    "walls",
    "profile",
    "profile_range",
];

/// The analysis keyword arguments the Python functions take (for their signatures and tests).
#[pyfunction]
fn analysis_keywords() -> Vec<&'static str> {
    ANALYSIS_KEYWORDS.to_vec()
}

/// The analysis settings of `options` (the keyword arguments of an entry point, `function`
/// named for the error of an unknown one), checked once.
pub(crate) fn analysis_options<'py>(
    py: Python<'py>,
    function: &str,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<AnalysisSettings> {
    let known = ANALYSIS_KEYWORDS;
    let empty = PyDict::new(py);
    let options = options.unwrap_or(&empty);
    for key in options.keys() {
        let key: String = key.extract()?;
        if !known.contains(&key.as_str()) {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "{function}() got an unexpected keyword argument '{key}' (its analysis options are {})",
                known.join(", ")
            )));
        }
    }
    let get = |k: &str| options.get_item(k).ok().flatten().filter(|v| !v.is_none());
    fn opt<'py, T>(v: Option<Bound<'py, PyAny>>, k: &str) -> PyResult<Option<T>>
    where
        T: for<'a> pyo3::FromPyObject<'a, 'py>,
    {
        v.map(|v| {
            v.extract::<T>().map_err(|e| {
                let e: PyErr = e.into();
                PyValueError::new_err(spelled(format!("{k}: {e}")))
            })
        })
        .transpose()
    }
    let extras = Extras {
        region: opt(get("region"), "region")?,
        centres: get("centres")
            .map(|c| c.str().map(|s| s.to_string()))
            .transpose()?,
        fast: opt(get("fast"), "fast")?,
        centres_seed: opt(get("centres_seed"), "centres_seed")?.unwrap_or(0),
        sweep_precision: opt(get("sweep_precision"), "sweep_precision")?,
        edge: opt(get("edge"), "edge")?,
        walls: opt(get("walls"), "walls")?.unwrap_or_default(),
        profile: opt(get("profile"), "profile")?,
        profile_range: opt(get("profile_range"), "profile_range")?,
        voronoi: opt(get("voronoi"), "voronoi")?.unwrap_or(false),
        surface_reach: get("surface_reach")
            .map(|v| length(&v, "surface_reach"))
            .transpose()?,
        rattlers: opt(get("rattlers"), "rattlers")?,
        fabric: opt(get("fabric"), "fabric")?.unwrap_or(false),
        xi: XiArgs {
            rdf_variable: opt(get("rdf_variable"), "rdf_variable")?,
            xi_max: opt(get("xi_max"), "xi_max")?,
            dxi: opt(get("dxi"), "dxi")?,
            size_classes: opt(get("size_classes"), "size_classes")?,
        },
    };
    let neighbours: String = opt(get("neighbours"), "neighbours")?.unwrap_or_else(|| "auto".into());
    settings(
        get("rmax").as_ref(),
        get("dr").as_ref(),
        opt(get("bins"), "bins")?,
        &neighbours,
        opt(get("l"), "l")?.unwrap_or_else(|| vec![4, 6]),
        opt(get("w"), "w")?.unwrap_or(false),
        opt(get("contact_tolerance"), "contact_tolerance")?.unwrap_or(1e-6),
        extras,
    )
}

/// The analysis settings of the keyword arguments, checked once.
#[allow(clippy::too_many_arguments)]
fn settings(
    rmax: Option<&Bound<'_, PyAny>>,
    dr: Option<&Bound<'_, PyAny>>,
    bins: Option<usize>,
    neighbours: &str,
    l: Vec<usize>,
    w: bool,
    contact_tolerance: f64,
    extras: Extras,
) -> PyResult<AnalysisSettings> {
    let rule: NeighbourRule = neighbours
        .parse()
        .map_err(|e| PyValueError::new_err(spelled(format!("neighbours: {e}"))))?;
    let region = match extras.region {
        Some(r) => Some(
            r.parse::<granpack::analysis::region::Region>()
                .map_err(|e| PyValueError::new_err(spelled(format!("region: {e}"))))?,
        ),
        None => None,
    };
    let xi = extras.xi.settings()?;
    let s = AnalysisSettings {
        // Missing lengths take the library's defaults (3 d, 0.01 d), the CLI's too.
        rdf: RdfSettings {
            r_max: match rmax {
                Some(r) => length(r, "rmax")?,
                None => RdfSettings::default().r_max,
            },
            bins: match (bins, dr) {
                (Some(n), _) => Bins::Count(n),
                (None, Some(dr)) => Bins::Width(length(dr, "dr")?),
                (None, None) => RdfSettings::default().bins,
            },
            centres: match (extras.centres, extras.fast) {
                (Some(_), Some(_)) => {
                    return Err(PyValueError::new_err(
                        "centres and fast: give one (fast chooses the centres)",
                    ))
                }
                (Some(c), None) => Some(granpack::analysis::rdf::CentreSample {
                    size: c.parse().map_err(|e: String| {
                        PyValueError::new_err(spelled(format!("centres: {e}")))
                    })?,
                    seed: extras.centres_seed,
                }),
                (None, Some(t)) => Some(granpack::analysis::rdf::CentreSample {
                    size: granpack::analysis::rdf::SampleSize::ErrorBelow(t),
                    seed: extras.centres_seed,
                }),
                (None, None) => None,
            },
            precision: match extras.sweep_precision {
                Some(p) => p.parse().map_err(|e: String| {
                    PyValueError::new_err(spelled(format!("sweep_precision: {e}")))
                })?,
                None => RdfSettings::default().precision,
            },
            edge: match extras.edge {
                Some(e) => e
                    .parse()
                    .map_err(|e: String| PyValueError::new_err(format!("edge: {e}")))?,
                None => RdfSettings::default().edge,
            },
        },
        contacts: ContactSettings {
            tolerance: contact_tolerance,
        },
        steinhardt: SteinhardtSettings {
            ls: l,
            wigner: w,
            rule,
        },
        region,
        voronoi: extras.voronoi,
        surface_reach: extras
            .surface_reach
            .unwrap_or(AnalysisSettings::default().surface_reach),
        rattlers: extras.rattlers,
        fabric: extras.fabric,
        contact_forces: false,
        walls: extras
            .walls
            .iter()
            .map(|w| {
                w.parse()
                    .map_err(|e: String| PyValueError::new_err(format!("walls: {e}")))
            })
            .collect::<PyResult<_>>()?,
        profile: extras
            .profile
            .as_deref()
            .map(|p| {
                granpack::analysis::profile::ProfileSettings::parse(
                    p,
                    extras.profile_range.as_deref(),
                )
            })
            .transpose()
            .map_err(|e| PyValueError::new_err(format!("profile: {e}")))?,
        xi,
    };
    s.validate()
        .map_err(|e| PyValueError::new_err(spelled(format!("{}: {e}", e.setting().key()))))?;
    Ok(s)
}

pub(crate) fn not_computed() -> PyErr {
    PyValueError::new_err("no frame computed yet: call compute(frame)")
}

/// The value as a Python object, the settings its texts name spelled as keyword arguments.
fn json_loads<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1(
        "loads",
        (spelled(
            serde_json::to_string(v).expect("JSON values serialise"),
        ),),
    )
}

/// A simulation box: `lo`, `hi` (file length units), per-axis `periodic`, and LAMMPS tilt
/// factors `(xy, xz, yz)` for a triclinic box.
#[pyclass(name = "Box", module = "granpack", frozen, skip_from_py_object)]
#[derive(Clone)]
struct PyBox {
    inner: SimBox,
}

#[pymethods]
impl PyBox {
    #[new]
    #[pyo3(signature = (lo, hi, periodic = [true, true, true], tilt = [0.0, 0.0, 0.0]))]
    fn new(lo: [f64; 3], hi: [f64; 3], periodic: [bool; 3], tilt: [f64; 3]) -> PyResult<Self> {
        for a in 0..3 {
            let l = hi[a] - lo[a];
            if !(l > 0.0 && l.is_finite() && lo[a].is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "box: axis {} runs from {} to {}: expected finite lo < hi",
                    ["x", "y", "z"][a],
                    lo[a],
                    hi[a]
                )));
            }
        }
        if tilt.iter().any(|t| !t.is_finite()) {
            return Err(PyValueError::new_err("box: tilt factors must be finite"));
        }
        if tilt.iter().any(|&t| t != 0.0) && !periodic.iter().all(|&p| p) {
            return Err(PyValueError::new_err(
                "box: a tilted box must be periodic on every axis",
            ));
        }
        Ok(PyBox {
            inner: SimBox::new(lo, hi, periodic).with_tilt(tilt),
        })
    }

    #[getter]
    fn lo<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.lo)
    }
    #[getter]
    fn hi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.hi)
    }
    #[getter]
    fn periodic(&self) -> (bool, bool, bool) {
        let p = self.inner.periodic;
        (p[0], p[1], p[2])
    }
    #[getter]
    fn tilt(&self) -> (f64, f64, f64) {
        let t = self.inner.tilt;
        (t[0], t[1], t[2])
    }
    /// Edge lengths (lx, ly, lz) of the untilted box.
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.lengths())
    }
    /// Volume lx·ly·lz (file length units cubed).
    #[getter]
    fn volume(&self) -> f64 {
        self.inner.volume()
    }
    fn __repr__(&self) -> String {
        let b = &self.inner;
        let flags = b.periodic.map(|p| if p { "True" } else { "False" });
        format!(
            "granpack.Box(lo={:?}, hi={:?}, periodic=({}, {}, {}), tilt={:?})",
            b.lo, b.hi, flags[0], flags[1], flags[2], b.tilt
        )
    }
    fn __eq__(&self, other: &PyBox) -> bool {
        self.inner == other.inner
    }
}

/// One snapshot: positions (N, 3) and radii (N,) in file length units, a box, ids and types.
#[pyclass(name = "Frame", module = "granpack", frozen)]
pub(crate) struct PyFrame {
    pub(crate) frame: Arc<Frame>,
    /// Index over all the files read (0 for a frame made from arrays).
    index: usize,
    positions: Py<PyArray2<f64>>,
    radii: Py<PyArray1<f64>>,
    simbox: Py<PyBox>,
}

impl PyFrame {
    /// A Python frame over a Rust frame: its columns move into NumPy arrays (no copy) that
    /// the frame then borrows.
    fn from_rust(py: Python<'_>, mut f: Frame, index: usize) -> PyResult<PyFrame> {
        let positions = points_array(py, std::mem::take(&mut f.positions).into_vec())?;
        let radii = std::mem::take(&mut f.radii).into_vec().into_pyarray(py);
        f.positions = borrow_points(&positions);
        f.radii = borrow_radii(&radii);
        Ok(PyFrame {
            simbox: Py::new(
                py,
                PyBox {
                    inner: f.simbox.clone(),
                },
            )?,
            frame: Arc::new(f),
            index,
            positions: positions.unbind(),
            radii: radii.unbind(),
        })
    }
}

fn borrow_points(a: &Bound<'_, PyArray2<f64>>) -> Buffer<[f64; 3]> {
    let n = a.shape()[0];
    // SAFETY: a C-contiguous (n, 3) float64 array (checked by the callers) is n [f64; 3];
    // `Keep` holds a reference to it for as long as the buffer lives.
    unsafe {
        Buffer::borrowed(
            a.data() as *const [f64; 3],
            n,
            Arc::new(Keep(a.clone().into_any().unbind())),
        )
    }
}

fn borrow_radii(a: &Bound<'_, PyArray1<f64>>) -> Buffer<f64> {
    // SAFETY: as in borrow_points, for a C-contiguous (n,) float64 array.
    unsafe {
        Buffer::borrowed(
            a.data() as *const f64,
            a.len(),
            Arc::new(Keep(a.clone().into_any().unbind())),
        )
    }
}

fn ints(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<i64>> {
    let np = numpy(obj.py())?;
    let kw = PyDict::new(obj.py());
    kw.set_item("dtype", "int64")?;
    let a = np.call_method("ascontiguousarray", (obj,), Some(&kw))?;
    let a = a
        .cast::<PyArray1<i64>>()
        .map_err(|_| PyValueError::new_err(format!("{what}: expected a 1-D array of integers")))?;
    if a.len() != n {
        return Err(PyValueError::new_err(format!(
            "{what}: {} values for {n} particles",
            a.len()
        )));
    }
    Ok(a.readonly().as_slice()?.to_vec())
}

#[pymethods]
impl PyFrame {
    /// `positions` (N, 3) and `radii` (N,) float64 C-order arrays are borrowed without a copy
    /// (other dtypes or layouts are converted once; positions outside a periodic box are
    /// wrapped into it on a copy, as the file readers do). Do not write to borrowed arrays while
    /// the frame is in use. `radii` may be one number for every particle. `ids` default to
    /// 1..N and must be distinct positive integers; `types` are optional integers.
    #[new]
    #[pyo3(signature = (positions, radii, r#box, ids = None, types = None, timestep = 0))]
    fn new(
        py: Python<'_>,
        positions: &Bound<'_, PyAny>,
        radii: &Bound<'_, PyAny>,
        r#box: Bound<'_, PyBox>,
        ids: Option<&Bound<'_, PyAny>>,
        types: Option<&Bound<'_, PyAny>>,
        timestep: u64,
    ) -> PyResult<PyFrame> {
        let pos = as_f64_array(positions)?;
        let pos = pos
            .cast::<PyArray2<f64>>()
            .map_err(|_| PyValueError::new_err("positions: expected an (N, 3) array"))?;
        if pos.shape()[1] != 3 {
            return Err(PyValueError::new_err(format!(
                "positions: expected shape (N, 3), got {:?}",
                pos.shape()
            )));
        }
        let n = pos.shape()[0];
        // One number of any numeric type (float, np.float32, np.int64, a 0-d array).
        let scalar = numpy(py)?
            .call_method1("ndim", (radii,))?
            .extract::<usize>()?
            == 0;
        let rad = if scalar {
            let value = numpy(py)?
                .call_method1("asarray", (radii, "float64"))
                .map_err(|_| {
                    PyValueError::new_err("radii: expected an (N,) array or one number")
                })?;
            numpy(py)?.call_method1("full", (n, value))?
        } else {
            as_f64_array(radii)?
        };
        let rad = rad
            .cast::<PyArray1<f64>>()
            .map_err(|_| PyValueError::new_err("radii: expected an (N,) array or one number"))?
            .clone();
        if rad.len() != n {
            return Err(PyValueError::new_err(format!(
                "radii: {} values for {n} positions",
                rad.len()
            )));
        }
        let simbox = r#box.get().inner.clone();
        let mut pos = pos.clone();
        {
            let p = borrow_points(&pos);
            let r = borrow_radii(&rad);
            if let Some(i) = r.iter().position(|&x| !(x > 0.0 && x.is_finite())) {
                return Err(PyValueError::new_err(format!(
                    "radii[{i}] = {}: radii must be positive and finite",
                    r[i]
                )));
            }
            if let Some(i) = p.iter().position(|x| x.iter().any(|c| !c.is_finite())) {
                return Err(PyValueError::new_err(format!(
                    "positions[{i}] = {:?}: positions must be finite",
                    p[i]
                )));
            }
            if p.iter().any(|&x| simbox.wrap(x) != x) {
                let wrapped: Vec<[f64; 3]> = p.iter().map(|&x| simbox.wrap(x)).collect();
                pos = points_array(py, wrapped)?;
            }
        }
        let ids: Vec<u64> = match ids {
            None => (1..=n as u64).collect(),
            Some(obj) => {
                let v = ints(obj, n, "ids")?;
                if let Some(i) = v.iter().position(|&x| x < 1) {
                    return Err(PyValueError::new_err(format!(
                        "ids[{i}] = {}: ids must be positive",
                        v[i]
                    )));
                }
                let mut sorted = v.clone();
                sorted.sort_unstable();
                if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
                    return Err(PyValueError::new_err(format!(
                        "ids: id {} appears more than once",
                        w[0]
                    )));
                }
                v.into_iter().map(|x| x as u64).collect()
            }
        };
        let types = types.map(|t| ints(t, n, "types")).transpose()?;
        let frame = Frame {
            source: "arrays".into(),
            index_in_file: 0,
            timestep,
            simbox,
            ids,
            types,
            positions: borrow_points(&pos),
            radii: borrow_radii(&rad),
            first_row_line: None,
        };
        Ok(PyFrame {
            frame: Arc::new(frame),
            index: 0,
            positions: pos.unbind(),
            radii: rad.unbind(),
            simbox: r#box.unbind(),
        })
    }

    /// Centres (N, 3), file length units: the array the frame reads (no copy).
    #[getter]
    fn positions(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.positions.clone_ref(py)
    }
    /// Radii (N,), file length units (no copy).
    #[getter]
    fn radii(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.radii.clone_ref(py)
    }
    #[getter(r#box)]
    fn get_box(&self, py: Python<'_>) -> Py<PyBox> {
        self.simbox.clone_ref(py)
    }
    /// Particle ids (uint64, a copy).
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_slice(py, &self.frame.ids)
    }
    /// Particle types (int64, a copy), or None.
    #[getter]
    fn types<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<i64>>> {
        self.frame
            .types
            .as_ref()
            .map(|t| PyArray1::from_slice(py, t))
    }
    #[getter]
    fn timestep(&self) -> u64 {
        self.frame.timestep
    }
    /// The file the frame was read from ("arrays" for a frame made from arrays).
    #[getter]
    fn source(&self) -> String {
        self.frame.source.clone()
    }
    /// Frame index within its file, from 0.
    #[getter]
    fn index_in_file(&self) -> usize {
        self.frame.index_in_file
    }
    /// Frame index over all the files read, from 0.
    #[getter]
    fn index(&self) -> usize {
        self.index
    }
    /// d = 2⟨r⟩, the length unit of every `…_over_d` result.
    #[getter]
    fn mean_diameter(&self) -> f64 {
        self.frame.mean_diameter()
    }
    /// Σ 4/3 π r³ / V (overlaps counted twice).
    #[getter]
    fn phi_nominal(&self) -> f64 {
        self.frame.phi_nominal()
    }
    /// Whether positions and radii are read in place from NumPy memory (always, unless a
    /// conversion was needed).
    #[getter]
    fn borrows_arrays(&self) -> bool {
        self.frame.positions.is_borrowed() && self.frame.radii.is_borrowed()
    }
    fn __len__(&self) -> usize {
        self.frame.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "granpack.Frame(N={}, source={:?}, frame_in_file={}, timestep={})",
            self.frame.len(),
            self.frame.source,
            self.frame.index_in_file,
            self.frame.timestep
        )
    }
}

/// `Frame.from_…` constructors: each calls the adapter of the same name in
/// `granpack._adapters`, which imports the other package only when called.
macro_rules! adapters {
    ($($name:ident $sig:literal: $doc:literal),* $(,)?) => {
        #[pymethods]
        impl PyFrame {
            $(
                #[doc = $doc]
                #[staticmethod]
                #[pyo3(signature = (*args, **kwargs), text_signature = $sig)]
                fn $name(
                    py: Python<'_>,
                    args: &Bound<'_, PyTuple>,
                    kwargs: Option<&Bound<'_, PyDict>>,
                ) -> PyResult<Py<PyAny>> {
                    adapter(py, stringify!($name), args, kwargs)
                }
            )*
        }
    };
}

adapters! {
    from_mdanalysis "(universe_or_atomgroup, radius=None, periodic=None)": "A frame of the current timestep of an MDAnalysis Universe or AtomGroup. `radius`: one number, an array per atom, or None for the atoms' `radii`. `periodic`: which axes are periodic, e.g. (True, True, False); MDAnalysis keeps no boundary flags, so without it every axis is periodic and a GranpackWarning says so.",
    from_ovito "(data_collection, periodic=None)": "A frame of an OVITO DataCollection (`pipeline.compute()`): positions, the `Radius` property, identifiers, types and the cell. `periodic`: three booleans replacing the cell's PBC flags (None keeps them).",
    from_freud "(box, points, radii, ids=None)": "A frame of a freud box (centred on the origin, periodic as its flags say), points and radii (one number or an array).",
    from_ase "(atoms, radius=None)": "A frame of an ASE Atoms object: positions, pbc and a lower-triangular cell from the origin. `radius`: one number, an array, or None for `atoms.arrays[\"radii\"]`.",
}

fn adapter(
    py: Python<'_>,
    name: &str,
    args: &Bound<'_, PyTuple>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyAny>> {
    Ok(py
        .import("granpack._adapters")?
        .getattr(name)?
        .call(args, kwargs)?
        .unbind())
}

/// Streams frames from files, in order (see `granpack.read`).
#[pyclass(name = "Reader", module = "granpack")]
struct PyReader {
    files: Vec<PathBuf>,
    next_file: usize,
    /// A Mutex only to make the class Sync for Python (one thread iterates at a time).
    reader: std::sync::Mutex<Option<DumpReader>>,
    options: ReadOptions,
    selection: FrameSelection,
    total: Option<usize>,
    last: Option<usize>,
    index: usize,
    done: bool,
    /// How many of the open reader's warnings were issued already.
    warned: usize,
}

#[pymethods]
impl PyReader {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<Option<PyFrame>> {
        loop {
            if self.done || self.last.is_some_and(|l| self.index > l) {
                self.done = true;
                return Ok(None);
            }
            let slot = self.reader.get_mut().expect("reader lock");
            if slot.is_none() {
                let Some(path) = self.files.get(self.next_file).cloned() else {
                    self.done = true;
                    return Ok(None);
                };
                self.next_file += 1;
                let options = self.options.clone();
                let r = py
                    .detach(move || DumpReader::open(&path, options))
                    .map_err(|e| dump_error(py, &e))?;
                *self.reader.get_mut().expect("reader lock") = Some(r);
            }
            let wanted = self.selection.contains(self.index, self.total);
            let mut reader = self
                .reader
                .get_mut()
                .expect("reader lock")
                .take()
                .expect("opened above");
            let (step, reader) = py.detach(move || {
                let step = if wanted {
                    reader.next_frame().map(|f| f.map(Some))
                } else {
                    reader.skip_frame().map(|more| more.then_some(None))
                };
                (step, reader)
            });
            // What the reader found to say (a --box it ignores, a column it guessed, ...).
            let fresh = reader.warnings.get(self.warned..).unwrap_or_default();
            warn_all(py, fresh.iter().map(String::as_str))?;
            self.warned = reader.warnings.len();
            match step {
                Err(e) => {
                    self.done = true;
                    return Err(dump_error(py, &e));
                }
                Ok(None) => self.warned = 0, // end of this file: the next one
                Ok(Some(None)) => {
                    self.index += 1;
                    *self.reader.get_mut().expect("reader lock") = Some(reader);
                }
                Ok(Some(Some(f))) => {
                    let index = self.index;
                    self.index += 1;
                    *self.reader.get_mut().expect("reader lock") = Some(reader);
                    py.check_signals()?;
                    return PyFrame::from_rust(py, f, index).map(Some);
                }
            }
        }
    }
}

pub(crate) fn paths_of(obj: &Bound<'_, PyAny>) -> PyResult<Vec<PathBuf>> {
    if let Ok(p) = obj.extract::<PathBuf>() {
        return Ok(vec![p]);
    }
    obj.try_iter()?
        .map(|p| p?.extract::<PathBuf>())
        .collect::<PyResult<_>>()
}

fn selection_of(frames: Option<&Bound<'_, PyAny>>) -> PyResult<FrameSelection> {
    let text = match frames {
        None => "::1".to_string(),
        Some(f) => match f.extract::<String>() {
            Ok(s) => s,
            Err(_) => match f.extract::<i64>() {
                Ok(i) => i.to_string(),
                Err(_) => f
                    .extract::<Vec<i64>>()
                    .map_err(|_| {
                        PyValueError::new_err(
                            "frames: expected a slice string such as \"0:-1:10\", an index or a list of indices",
                        )
                    })?
                    .iter()
                    .map(|i| i.to_string())
                    .collect::<Vec<_>>()
                    .join(","),
            },
        },
    };
    text.parse::<FrameSelection>()
        .map_err(|e| PyValueError::new_err(spelled(format!("frames: {e}"))))
}

fn read_options(
    radius: Option<f64>,
    r#box: Option<&Bound<'_, PyBox>>,
    outside: Option<&str>,
    diameter_scale: Option<f64>,
) -> PyResult<ReadOptions> {
    if radius.is_some_and(|r| !(r > 0.0 && r.is_finite())) {
        return Err(PyValueError::new_err("radius must be positive and finite"));
    }
    if diameter_scale.is_some_and(|f| !(f > 0.0 && f.is_finite())) {
        return Err(PyValueError::new_err(
            "diameter_scale must be a positive, finite factor, e.g. 1.0008",
        ));
    }
    Ok(ReadOptions {
        radius_override: radius,
        simbox: r#box.map(|b| b.get().inner.clone()),
        diameter_scale,
        outside: match outside {
            Some(o) => o
                .parse()
                .map_err(|e: String| PyValueError::new_err(format!("outside: {e}")))?,
            None => Default::default(),
        },
    })
}

/// Streams the frames of one file or several (in order) as `Frame`s, with the reader of the
/// command line. `frames` selects as `--frames` does (a slice string "start:stop:step", an
/// index or a list of indices over all the files). `radius` is for dumps without a size column;
/// `box` for formats that store none (VTK, .xyzd); `outside="drop"` leaves out the particles
/// whose centres lie beyond a wall (by default they refuse the frame, as `--outside`);
/// `diameter_scale` multiplies every radius as it is read (as `--diameter-scale`).
#[pyfunction]
#[pyo3(signature = (path_or_paths, frames = None, radius = None, r#box = None, outside = None, diameter_scale = None))]
fn read(
    path_or_paths: &Bound<'_, PyAny>,
    frames: Option<&Bound<'_, PyAny>>,
    radius: Option<f64>,
    r#box: Option<&Bound<'_, PyBox>>,
    outside: Option<&str>,
    diameter_scale: Option<f64>,
) -> PyResult<PyReader> {
    let py = path_or_paths.py();
    let given = paths_of(path_or_paths)?;
    // In timestep order, as the command line reads them.
    let (files, note) = py
        .detach(|| granpack::io::dump::in_timestep_order(&given))
        .map_err(|e| dump_error(py, &e))?;
    warn_all(py, note.iter().map(String::as_str))?;
    let selection = selection_of(frames)?;
    let total = if selection.needs_total() {
        let mut t = 0;
        for f in &files {
            t += count_frames(f).map_err(|e| dump_error(py, &e))?;
        }
        Some(t)
    } else {
        None
    };
    Ok(PyReader {
        files,
        next_file: 0,
        reader: std::sync::Mutex::new(None),
        options: read_options(radius, r#box, outside, diameter_scale)?,
        last: selection.last_possible(total),
        selection,
        total,
        index: 0,
        done: false,
        warned: 0,
    })
}

/// g(r) results as arrays, named as the columns of rdf.csv.
fn rdf_arrays<'py>(py: Python<'py>, r: &Rdf) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let column =
        |f: &dyn Fn(usize) -> f64| (0..r.bins()).map(f).collect::<Vec<_>>().into_pyarray(py);
    d.set_item("r_lo", column(&|k| r.r_lo(k)))?;
    d.set_item("r_hi", column(&|k| r.r_hi(k)))?;
    d.set_item("r_mid", column(&|k| r.r_mid(k)))?;
    d.set_item("r_over_d", column(&|k| r.r_mid(k) / r.mean_diameter))?;
    d.set_item("pairs_ordered", r.counts.clone().into_pyarray(py))?;
    d.set_item("ideal_pairs", r.ideal.clone().into_pyarray(py))?;
    d.set_item("g", r.g().into_pyarray(py))?;
    d.set_item("n_r", r.running_coordination().into_pyarray(py))?;
    Ok(d)
}

/// Per-particle results in file order, named and ordered as the columns of particles.csv
/// (`schema::PARTICLES`); `type` is None when the file has none.
fn particle_arrays<'py>(py: Python<'py>, a: FrameAnalysis) -> PyResult<Bound<'py, PyDict>> {
    let p = a.particles;
    let ls: Vec<usize> = p.orders.iter().map(|o| o.0).collect();
    let wigner = p.orders.iter().any(|o| o.3.is_some());
    let mut arrays: std::collections::HashMap<String, Bound<'py, PyAny>> = Default::default();
    arrays.insert("id".into(), p.ids.into_pyarray(py).into_any());
    arrays.insert(
        "type".into(),
        match p.types {
            Some(t) => t.into_pyarray(py).into_any(),
            None => py.None().into_bound(py),
        },
    );
    arrays.insert("radius".into(), p.radii.into_pyarray(py).into_any());
    arrays.insert("contacts".into(), p.contacts.into_pyarray(py).into_any());
    arrays.insert(
        "neighbours".into(),
        p.neighbours.into_pyarray(py).into_any(),
    );
    for (l, w) in p.averaged_w {
        arrays.insert(format!("avg_w{l}"), w.into_pyarray(py).into_any());
    }
    for (l, q, q_avg, w) in p.orders {
        arrays.insert(format!("q{l}"), q.into_pyarray(py).into_any());
        arrays.insert(format!("avg_q{l}"), q_avg.into_pyarray(py).into_any());
        if let Some(w) = w {
            arrays.insert(format!("w{l}"), w.into_pyarray(py).into_any());
        }
    }
    let layout = schema::Layout {
        ls,
        region: p.in_region.is_some(),
        voronoi: p.voronoi.is_some(),
        rattlers: p.rattler.is_some(),
        fabric: false,
        load: p.load.is_some(),
        walls: false,
        xi: false,
        wigner,
        sampled: false,
    };
    if let Some(k) = p.in_region {
        arrays.insert("in_region".into(), k.into_pyarray(py).into_any());
    }
    if let Some(k) = p.rattler {
        arrays.insert("rattler".into(), k.into_pyarray(py).into_any());
    }
    if let Some(l) = p.load {
        arrays.insert("sigma1".into(), l.sigma1.into_pyarray(py).into_any());
        arrays.insert("chain".into(), l.chain.into_pyarray(py).into_any());
    }
    if let Some(v) = p.voronoi {
        arrays.insert(
            "voronoi_volume".into(),
            v.volume.into_pyarray(py).into_any(),
        );
        arrays.insert("local_phi".into(), v.local_phi.into_pyarray(py).into_any());
        arrays.insert("voronoi_faces".into(), v.faces.into_pyarray(py).into_any());
        arrays.insert("voronoi_area".into(), v.area.into_pyarray(py).into_any());
        arrays.insert("wall_cell".into(), v.wall.into_pyarray(py).into_any());
        arrays.insert("surface_cell".into(), v.surface.into_pyarray(py).into_any());
    }
    let d = PyDict::new(py);
    for name in schema::particle_columns(&layout, wigner, false) {
        let v = arrays
            .remove(&name)
            .unwrap_or_else(|| panic!("particle column {name} has no array"));
        d.set_item(name, v)?;
    }
    Ok(d)
}

/// Everything `granpack analyse` computes for one frame.
#[pyclass(name = "Analysis", module = "granpack", frozen)]
struct PyAnalysis {
    /// The frame's record, equal to its entry in summary.json.
    #[pyo3(get)]
    summary: Py<PyAny>,
    /// g(r): r_lo, r_hi, r_mid, r_over_d, pairs_ordered, ideal_pairs, g, n_r.
    #[pyo3(get)]
    rdf: Py<PyDict>,
    /// Per particle, file order: id, type, radius, contacts, neighbours, q{l}, avg_q{l}, w{l}.
    #[pyo3(get)]
    particles: Py<PyDict>,
    /// Wall time of each stage (s): neighbours, rdf, contacts, bond_list, steinhardt, gather.
    #[pyo3(get)]
    times: Py<PyAny>,
    /// N and two headline metrics, read through their schema handles when computed.
    repr: String,
}

#[pymethods]
impl PyAnalysis {
    /// The per-particle table as a pandas DataFrame (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas").map_err(|_| {
            pyo3::exceptions::PyImportError::new_err("to_pandas needs pandas: pip install pandas")
        })?;
        let d = PyDict::new(py);
        for (k, v) in self.particles.bind(py).iter() {
            if !v.is_none() {
                d.set_item(k, v)?;
            }
        }
        pd.call_method1("DataFrame", (d,))
    }

    fn __repr__(&self) -> String {
        self.repr.clone()
    }
}

fn analysis_object(py: Python<'_>, index: usize, a: FrameAnalysis) -> PyResult<PyAnalysis> {
    let summary = json_loads(py, &schema::frame_json(index, &a))?;
    let times = json_loads(
        py,
        &serde_json::to_value(&a.times).expect("times serialise"),
    )?;
    let rdf = rdf_arrays(py, &a.rdf)?;
    let shown = [schema::metric::PEAK_G, schema::metric::Z_MEAN]
        .map(|m| format!("{}={}", m.as_str(), m.column().read(&a)));
    let repr = format!("granpack.Analysis(n={}, {})", a.info.n, shown.join(", "));
    let particles = particle_arrays(py, a)?;
    Ok(PyAnalysis {
        summary: summary.unbind(),
        rdf: rdf.unbind(),
        particles: particles.unbind(),
        times: times.unbind(),
        repr,
    })
}

/// g(r), contacts and Steinhardt order of one frame, as `granpack analyse` computes them.
#[pyfunction]
#[pyo3(signature = (frame, *, threads = None, **options), text_signature = "(frame, *, threads=None, rmax=None, dr=None, bins=None, neighbours=\"cutoff:1.2d\", l=(4, 6), w=False, contact_tolerance=1e-06, region=None, voronoi=False, surface_reach=None, rattlers=None, fabric=False, rdf_variable=None, xi_max=None, dxi=None, size_classes=None, centres=None, centres_seed=0, fast=None, sweep_precision=None, edge=None, walls=None, profile=None, profile_range=None)")]
fn analyse(
    py: Python<'_>,
    frame: &PyFrame,
    threads: Option<usize>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyAnalysis> {
    let s = analysis_options(py, "analyse", options)?;
    let f = frame.frame.clone();
    let a = interruptible(py, threads, |cancel| {
        FrameAnalysis::compute_cancellable(&f, &s, cancel)
    })?
    .map_err(analysis_error)?;
    warn_all(py, analysis_warnings(&a).iter().map(String::as_str))?;
    analysis_object(py, frame.index, a)
}

/// g(r) of frames, summed over frames as the command line sums them (`granpack.Rdf`).
#[pyclass(name = "Rdf", module = "granpack")]
struct PyRdf {
    settings: RdfSettings,
    region: Option<granpack::analysis::region::Region>,
    threads: Option<usize>,
    rdf: Option<Rdf>,
}

impl PyRdf {
    fn get(&self) -> PyResult<&Rdf> {
        self.rdf.as_ref().ok_or_else(not_computed)
    }
}

#[pymethods]
impl PyRdf {
    #[new]
    #[pyo3(signature = (rmax = None, dr = None, bins = None, region = None, centres = None, centres_seed = 0, sweep_precision = None, edge = None, threads = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        rmax: Option<&Bound<'_, PyAny>>,
        dr: Option<&Bound<'_, PyAny>>,
        bins: Option<usize>,
        region: Option<String>,
        centres: Option<&Bound<'_, PyAny>>,
        centres_seed: u64,
        sweep_precision: Option<String>,
        edge: Option<String>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let s = settings(
            rmax,
            dr,
            bins,
            "cutoff:1.2d",
            vec![6],
            false,
            0.0,
            Extras {
                region,
                centres: centres
                    .map(|c| c.str().map(|s| s.to_string()))
                    .transpose()?,
                centres_seed,
                sweep_precision,
                edge,
                ..Extras::default()
            },
        )?;
        Ok(PyRdf {
            settings: s.rdf,
            region: s.region,
            threads,
            rdf: None,
        })
    }

    /// Adds `frame`'s pair counts (or starts anew with `reset=True`); returns self.
    #[pyo3(signature = (frame, reset = true))]
    fn compute<'py>(
        slf: Bound<'py, Self>,
        frame: &PyFrame,
        reset: bool,
    ) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let (s, region, threads) = {
            let me = slf.borrow();
            (me.settings, me.region.clone(), me.threads)
        };
        let f = frame.frame.clone();
        let r = interruptible(py, threads, |_| rdf_of(&f, &s, region.as_ref()))?
            .map_err(analysis_error)?;
        slf.borrow_mut().accumulate(r, reset)?;
        Ok(slf)
    }

    /// Adds another accumulated g(r) (same bins), as the command line sums frames.
    fn add(&mut self, other: &PyRdf) -> PyResult<()> {
        let r = other.get()?.clone();
        self.accumulate(r, false)
    }

    /// The g(r) record (settings, normalisation, peak, first minimum, CN), as in summary.json.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_loads(py, &schema::rdf_json(self.get()?))
    }
    /// Arrays r_lo, r_hi, r_mid, r_over_d, pairs_ordered, ideal_pairs, g, n_r.
    #[getter]
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        rdf_arrays(py, self.get()?)
    }
    #[getter]
    fn g<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.get()?.g().into_pyarray(py))
    }
    #[getter]
    fn r_mid<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let r = self.get()?;
        Ok((0..r.bins())
            .map(|k| r.r_mid(k))
            .collect::<Vec<_>>()
            .into_pyarray(py))
    }
    #[getter]
    fn frames(&self) -> usize {
        self.rdf.as_ref().map_or(0, |r| r.frames)
    }

    /// The pickled state: the settings and the summed g(r) through their serde forms (JSON
    /// with round-trip floats, so that an unpickled Rdf adds frames to the same bits).
    fn __getstate__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item(
            "settings",
            serde_json::to_string(&self.settings).expect("serialise"),
        )?;
        d.set_item("threads", self.threads)?;
        let rdf = self
            .rdf
            .as_ref()
            .map(|r| serde_json::to_string(r).expect("serialise"));
        d.set_item("rdf", rdf)?;
        Ok(d)
    }

    fn __setstate__(&mut self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
            d.get_item(k)?
                .ok_or_else(|| PyValueError::new_err(format!("Rdf state without {k}")))
        };
        self.threads = get("threads")?.extract()?;
        self.rdf = match get("rdf")?.extract::<Option<String>>()? {
            Some(json) => Some(
                serde_json::from_str(&json)
                    .map_err(|e| PyValueError::new_err(spelled(format!("Rdf state: {e}"))))?,
            ),
            None => None,
        };
        Ok(())
    }

    fn __getnewargs__(&self) -> (Option<f64>,) {
        (None,)
    }
}

impl PyRdf {
    fn accumulate(&mut self, r: Rdf, reset: bool) -> PyResult<()> {
        match (&mut self.rdf, reset) {
            (Some(acc), false) => acc.add(&r).map_err(|e| {
                PyValueError::new_err(format!(
                    "{e}: give rmax and dr in d (the default) or use the same box for every frame"
                ))
            }),
            _ => {
                self.rdf = Some(r);
                Ok(())
            }
        }
    }
}

/// Direct contacts: |r_ij| <= (r_i + r_j)(1 + tolerance) (`granpack.Contacts`).
#[pyclass(name = "Contacts", module = "granpack")]
struct PyContacts {
    settings: ContactSettings,
    region: Option<granpack::analysis::region::Region>,
    threads: Option<usize>,
    result: Option<(
        granpack::analysis::contacts::ContactSummary,
        Py<PyArray1<u32>>,
    )>,
}

#[pymethods]
impl PyContacts {
    #[new]
    #[pyo3(signature = (tolerance = 1e-6, region = None, threads = None))]
    fn new(tolerance: f64, region: Option<String>, threads: Option<usize>) -> PyResult<Self> {
        let s = AnalysisSettings {
            contacts: ContactSettings { tolerance },
            ..Default::default()
        };
        s.validate()
            .map_err(|e| PyValueError::new_err(spelled(format!("tolerance: {e}"))))?;
        let region = match region {
            Some(r) => Some(
                r.parse::<granpack::analysis::region::Region>()
                    .map_err(|e| PyValueError::new_err(spelled(format!("region: {e}"))))?,
            ),
            None => None,
        };
        Ok(PyContacts {
            settings: s.contacts,
            region,
            threads,
            result: None,
        })
    }

    fn compute<'py>(slf: Bound<'py, Self>, frame: &PyFrame) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let (s, region, threads) = {
            let me = slf.borrow();
            (me.settings.clone(), me.region.clone(), me.threads)
        };
        let f = frame.frame.clone();
        let (summary, counts) =
            interruptible(py, threads, |_| contacts_of(&f, &s, region.as_ref()))?
                .map_err(analysis_error)?;
        slf.borrow_mut().result = Some((summary, counts.into_pyarray(py).unbind()));
        Ok(slf)
    }

    /// Contacts per particle, file order.
    #[getter]
    fn contacts(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u32>>> {
        Ok(self.get()?.1.clone_ref(py))
    }
    /// Mean contact number Z = 2 (contacting pairs) / N.
    #[getter]
    fn z_mean(&self) -> PyResult<f64> {
        Ok(self.get()?.0.z_mean)
    }
    #[getter]
    fn pairs(&self) -> PyResult<usize> {
        Ok(self.get()?.0.pairs)
    }
    #[getter]
    fn no_contact(&self) -> PyResult<usize> {
        Ok(self.get()?.0.no_contact)
    }
    /// Mean (r_i + r_j − |r_ij|)/(r_i + r_j) over contacts (None without contacts).
    #[getter]
    fn mean_overlap_over_d(&self) -> PyResult<Option<f64>> {
        Ok(self.get()?.0.mean_overlap_over_d)
    }
    #[getter]
    fn max_overlap_over_d(&self) -> PyResult<Option<f64>> {
        Ok(self.get()?.0.max_overlap_over_d)
    }
}

impl PyContacts {
    fn get(
        &self,
    ) -> PyResult<&(
        granpack::analysis::contacts::ContactSummary,
        Py<PyArray1<u32>>,
    )> {
        self.result.as_ref().ok_or_else(not_computed)
    }
}

/// Steinhardt bond order q_l (Lechner–Dellago averaged with `average=True`, ŵ_l with `w=True`).
#[pyclass(name = "Steinhardt", module = "granpack")]
struct PySteinhardt {
    settings: AnalysisSettings,
    average: bool,
    threads: Option<usize>,
    particles: Option<Py<PyDict>>,
    global: Vec<(usize, Option<f64>)>,
}

#[pymethods]
impl PySteinhardt {
    #[new]
    #[pyo3(signature = (l = vec![4, 6], neighbours = "auto", average = false, w = false, threads = None))]
    fn new(
        l: Vec<usize>,
        neighbours: &str,
        average: bool,
        w: bool,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        // The analysis of `analyse` with its default g(r), so that the bonds are enumerated in
        // the same order and the values are the same bits (the neighbour layer's cells follow
        // the analysis range).
        let s = settings(None, None, None, neighbours, l, w, 1e-6, Extras::default())?;
        Ok(PySteinhardt {
            settings: s,
            average,
            threads,
            particles: None,
            global: Vec::new(),
        })
    }

    fn compute<'py>(slf: Bound<'py, Self>, frame: &PyFrame) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let (s, threads) = {
            let me = slf.borrow();
            (me.settings.clone(), me.threads)
        };
        let f = frame.frame.clone();
        let a = interruptible(py, threads, |cancel| {
            FrameAnalysis::compute_cancellable(&f, &s, cancel)
        })?
        .map_err(analysis_error)?;
        warn_all(py, analysis_warnings(&a).iter().map(String::as_str))?;
        let global = a
            .steinhardt
            .orders
            .iter()
            .map(|o| (o.l, o.global))
            .collect();
        let particles = particle_arrays(py, a)?;
        let mut me = slf.borrow_mut();
        me.particles = Some(particles.unbind());
        me.global = global;
        drop(me);
        Ok(slf)
    }

    /// Per-particle order (file order): q_l, or q̄_l with average=True; shape (N,) for one l,
    /// (N, len(l)) for several (as freud's particle_order). NaN for particles without bonds.
    #[getter]
    fn particle_order<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let p = self.particles.as_ref().ok_or_else(not_computed)?.bind(py);
        let prefix = if self.average { "avg_q" } else { "q" };
        let cols: Vec<Bound<'py, PyAny>> = self
            .settings
            .steinhardt
            .ls
            .iter()
            .map(|l| {
                p.get_item(format!("{prefix}{l}"))
                    .map(|v| v.expect("computed"))
            })
            .collect::<PyResult<_>>()?;
        if cols.len() == 1 {
            return Ok(cols.into_iter().next().expect("one"));
        }
        numpy(py)?.call_method1("column_stack", (PyList::new(py, cols)?,))
    }
    /// Every per-particle array: q{l}, avg_q{l}, w{l}, neighbours, ….
    #[getter]
    fn particles(&self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        Ok(self
            .particles
            .as_ref()
            .ok_or_else(not_computed)?
            .clone_ref(py))
    }
    /// Global Q_l from q_lm summed over every bond of the frame, per l.
    #[getter]
    fn order(&self) -> Vec<Option<f64>> {
        self.global.iter().map(|g| g.1).collect()
    }
}

/// Analyses the selected frames of `paths` as `granpack analyse` does; returns
/// (frame records as JSON text, each frame's g(r), warnings). Used by `analyse_many`'s workers.
#[pyfunction]
#[pyo3(signature = (paths, frames, *, radius = None, threads = None, **options))]
fn analyse_files(
    py: Python<'_>,
    paths: &Bound<'_, PyAny>,
    frames: Option<&Bound<'_, PyAny>>,
    radius: Option<f64>,
    threads: Option<usize>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Vec<String>, Vec<PyRdf>, Vec<String>)> {
    let s = analysis_options(py, "analyse_many", options)?;
    let files = paths_of(paths)?;
    let options = BatchOptions {
        settings: s.clone(),
        frames: selection_of(frames)?,
        read: read_options(radius, None, None, None)?,
        ..BatchOptions::default()
    };
    let (records, rdfs, result) = interruptible(py, threads, |cancel| {
        let mut records = Vec::new();
        let mut rdfs = Vec::new();
        let mut frame_warnings = Vec::new();
        let mut result = batch_analyse(&files, &options, &mut |_| {}, &mut |f| {
            if cancel.load(Ordering::Relaxed) {
                return Err(std::io::Error::other("cancelled"));
            }
            records.push(spelled(schema::frame_json(f.index, f.analysis)));
            rdfs.push(f.analysis.rdf.clone());
            for w in analysis_warnings(f.analysis) {
                let info = &f.analysis.info;
                frame_warnings.push(format!("{} frame {}: {w}", info.file, info.frame_in_file));
            }
            Ok(())
        });
        // What the command line prints: the frames' warnings, then the reading's.
        frame_warnings.append(&mut result.warnings);
        result.warnings = frame_warnings;
        (records, rdfs, result)
    })?;
    match result.error {
        Some(BatchError::Input(e)) => Err(dump_error(py, &e)),
        Some(e @ BatchError::Analysis { .. }) => Err(analysis_error(e.to_string())),
        Some(BatchError::Cancelled { .. }) => Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "interrupted",
        )),
        None => Ok((
            records,
            rdfs.into_iter()
                .map(|r| PyRdf {
                    settings: s.rdf,
                    region: s.region.clone(),
                    threads,
                    rdf: Some(r),
                })
                .collect(),
            result.warnings.iter().map(spelled).collect(),
        )),
    }
}

/// Frames in the files (what a selection with negative indices counts from).
#[pyfunction]
fn frame_count(py: Python<'_>, paths: &Bound<'_, PyAny>) -> PyResult<usize> {
    let mut t = 0;
    for f in paths_of(paths)? {
        t += py
            .detach(|| count_frames(&f))
            .map_err(|e| dump_error(py, &e))?;
    }
    Ok(t)
}

/// The frame indices a selection picks out of `total` frames.
#[pyfunction]
fn select_frames(frames: Option<&Bound<'_, PyAny>>, total: usize) -> PyResult<Vec<usize>> {
    let s = selection_of(frames)?;
    Ok((0..total).filter(|&i| s.contains(i, Some(total))).collect())
}

struct Collect<'a> {
    /// Each milestone's frame, or (`None`) a pour's settled bed.
    frames: Vec<(
        Option<granpack::sim::Milestone>,
        Frame,
        granpack::sim::Diagnostics,
    )>,
    cancel: &'a AtomicBool,
    /// Writes the snapshots as `granpack generate` does, when `out` is given.
    writer: Option<granpack::sim::output::SnapshotWriter<'a>>,
}

impl granpack::sim::Observer for Collect<'_> {
    fn milestone(
        &mut self,
        m: &granpack::sim::Milestone,
        sim: &dyn granpack::sim::Stepper,
        d: &granpack::sim::Diagnostics,
    ) -> anyhow::Result<()> {
        if self.cancel.load(Ordering::Relaxed) {
            anyhow::bail!("cancelled");
        }
        if let Some(w) = self.writer.as_mut() {
            w.milestone(m, sim, d)?;
        }
        let (mut f, _) = granpack::sim::output::snapshot_frame(sim);
        f.source = format!("{}.dump", granpack::sim::output::snapshot_stem(m.target));
        self.frames.push((Some(m.clone()), f, d.clone()));
        Ok(())
    }

    fn relaxed(
        &mut self,
        sim: &dyn granpack::sim::Stepper,
        d: &granpack::sim::Diagnostics,
    ) -> anyhow::Result<()> {
        if let Some(w) = self.writer.as_mut() {
            w.relaxed(sim, d)?;
        }
        let stem = sim.snapshot_stems().0;
        if sim.is_pour() {
            let (mut f, _) = granpack::sim::output::snapshot_frame(sim);
            f.source = format!("{stem}.dump");
            self.frames.push((None, f, d.clone()));
        }
        Ok(())
    }

    fn relaxation_frame(
        &mut self,
        index: u64,
        sim: &dyn granpack::sim::Stepper,
        d: &granpack::sim::Diagnostics,
    ) -> anyhow::Result<()> {
        match self.writer.as_mut() {
            Some(w) => w.relaxation_frame(index, sim, d),
            None => Ok(()),
        }
    }
}

/// Grows a packing (the simulator of `granpack generate`) and returns, per milestone, a dict
/// with `milestone` (the target φ), `step`, `phi` (exact nominal φ), `frame` and `diagnostics`;
/// a pour returns one, its settled bed (`milestone` = "settled", `phi` over its box).
/// `scene` is a scene file (TOML), a built-in scene's name ("pour-box") or None for the
/// reference scene; `set` a list of
/// "key=value" overrides; with `out` the snapshots, scene.toml and run.json are also written
/// there, as `granpack generate --out` writes them.
#[pyfunction]
#[pyo3(signature = (scene = None, seed = None, set = None, out = None, threads = None))]
fn generate<'py>(
    py: Python<'py>,
    scene: Option<PathBuf>,
    seed: Option<u64>,
    set: Option<Vec<String>>,
    out: Option<PathBuf>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyList>> {
    let scene = study::scene_of(scene, seed, set)?;
    if let Some(why) = scene.takes_no_snapshot() {
        return Err(PyValueError::new_err(why));
    }
    let result = interruptible(py, threads, |cancel| -> anyhow::Result<_> {
        let mut sim = granpack::sim::build(&scene, scene.engine.options())?;
        let _lock = out
            .as_ref()
            .map(|d| granpack::io::atomic::prepare_output_dir(d))
            .transpose()?;
        let writer = match &out {
            Some(dir) => {
                granpack::sim::output::remove_snapshots(dir)?;
                granpack::io::atomic::write_text(&dir.join("scene.toml"), &scene.to_toml())?;
                Some(granpack::sim::output::SnapshotWriter::new(
                    dir.clone(),
                    &scene,
                ))
            }
            None => None,
        };
        let relax_every = if out.is_some() {
            scene.output.relax_snapshot_every
        } else {
            0
        };
        let mut c = Collect {
            frames: Vec::new(),
            cancel,
            writer,
        };
        let report = granpack::sim::run_with_frames(sim.as_mut(), &mut c, relax_every)?;
        if let Some(dir) = &out {
            granpack::sim::output::write_run_report(
                dir,
                &scene,
                &report,
                rayon::current_num_threads(),
            )?;
        }
        if let Some(why) = report.blow_up {
            anyhow::bail!("{why}");
        }
        Ok((c.frames, report.warnings))
    })?;
    let (frames, warnings) = result.map_err(|e| analysis_error(format!("{e:#}")))?;
    warn_all(py, warnings.iter().map(|w| w.text.as_str()))?;
    let list = PyList::empty(py);
    for (m, f, d) in frames {
        let item = PyDict::new(py);
        match m {
            Some(m) => {
                item.set_item("milestone", m.target)?;
                item.set_item("step", m.step)?;
                item.set_item("phi", m.phi)?;
            }
            None => {
                item.set_item("milestone", granpack::sim::SETTLED_STEM)?;
                item.set_item("step", d.step)?;
                item.set_item("phi", d.volume_fraction)?;
            }
        }
        item.set_item("frame", PyFrame::from_rust(py, f, 0)?)?;
        item.set_item(
            "diagnostics",
            json_loads(
                py,
                &serde_json::to_value(&d).expect("diagnostics serialise"),
            )?,
        )?;
        list.append(item)?;
    }
    Ok(list)
}

/// Runs the command line in this process: `cli(["analyse", "a.dump", "--out", "res"])`;
/// returns its exit code (0 success, 1 bad input or failed work, 2 usage).
#[pyfunction]
fn cli(py: Python<'_>, args: Vec<String>) -> PyResult<u8> {
    let argv: Vec<String> = std::iter::once("granpack".to_string())
        .chain(args)
        .collect();
    Ok(py.detach(move || granpack_cli::run_from(argv)))
}

/// Every result field: (group, key, metrics.csv column or None, unit, definition).
#[pyfunction]
fn schema_fields() -> Vec<(String, String, Option<String>, String, String)> {
    let mut out = Vec::new();
    for g in schema::GROUPS {
        let group = match (g.key, g.per_order) {
            (None, _) => String::new(),
            (Some(k), false) => k.to_string(),
            (Some(k), true) => format!("{k}.q{{l}}"),
        };
        for f in g.fields {
            let col = f.column.map(|c| {
                if g.per_order {
                    format!("q{{l}}_{c}")
                } else {
                    c.to_string()
                }
            });
            out.push((
                group.clone(),
                f.key.to_string(),
                col,
                f.unit.to_string(),
                spelled(f.definition),
            ));
        }
    }
    out
}

/// The metrics.csv header for orders `l`.
#[pyfunction]
#[pyo3(signature = (l = vec![4, 6]))]
fn metrics_columns(l: Vec<usize>) -> Vec<String> {
    schema::metrics_header(&schema::Layout::orders(&l))
}

#[pymodule]
fn _granpack(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DumpError", py.get_type::<DumpError>())?;
    m.add("AnalysisError", py.get_type::<AnalysisError>())?;
    m.add("GranpackWarning", py.get_type::<GranpackWarning>())?;
    m.add_class::<PyBox>()?;
    m.add_class::<PyFrame>()?;
    m.add_class::<PyReader>()?;
    m.add_class::<PyAnalysis>()?;
    m.add_class::<PyRdf>()?;
    m.add_class::<PyContacts>()?;
    m.add_class::<PySteinhardt>()?;
    m.add_class::<load::PyContactFrame>()?;
    m.add_class::<load::PyFabric>()?;
    m.add_class::<load::PyStress>()?;
    m.add_function(wrap_pyfunction!(load::read_contacts, m)?)?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(analyse, m)?)?;
    m.add_function(wrap_pyfunction!(analyse_files, m)?)?;
    m.add_function(wrap_pyfunction!(frame_count, m)?)?;
    m.add_function(wrap_pyfunction!(select_frames, m)?)?;
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add_function(wrap_pyfunction!(study::run, m)?)?;
    m.add_function(wrap_pyfunction!(study::tradeoff, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_keywords, m)?)?;
    m.add_function(wrap_pyfunction!(schema_fields, m)?)?;
    m.add_function(wrap_pyfunction!(metrics_columns, m)?)?;
    Ok(())
}
