//! `granpack.read_contacts`, `granpack.Fabric` and `granpack.Stress`: contact files and what
//! their contacts and forces add up to, computed by the analyser `granpack analyse --fabric
//! --contacts` runs, so that the numbers are the same bits.

use crate::{
    analysis_error, analysis_warnings, dump_error, interruptible, not_computed, paths_of,
    points_array, spelled, warn_all, PyFrame,
};
use granpack::analysis::contacts::ContactSettings;
use granpack::analysis::fabric::{Fabric, Sym};
use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::load::LoadSummary;
use granpack::analysis::settings::AnalysisSettings;
use granpack::io::contacts::{ContactColumnMap, ContactFrame, ContactReader};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

/// One timestep of a contact file: the entries with a force, in file order.
#[pyclass(name = "ContactFrame", module = "granpack", frozen)]
pub(crate) struct PyContactFrame {
    frame: Arc<ContactFrame>,
}

/// `v` copied into an (N, 3) array.
fn rows(py: Python<'_>, v: &[[f64; 3]]) -> Py<PyArray2<f64>> {
    points_array(py, v.to_vec()).expect("n × 3 values").unbind()
}

#[pymethods]
impl PyContactFrame {
    #[getter]
    fn timestep(&self) -> u64 {
        self.frame.timestep
    }
    /// The file it was read from.
    #[getter]
    fn source(&self) -> String {
        self.frame.source.clone()
    }
    #[getter]
    fn id1(&self, py: Python<'_>) -> Py<PyArray1<u64>> {
        self.frame.id1.clone().into_pyarray(py).unbind()
    }
    #[getter]
    fn id2(&self, py: Python<'_>) -> Py<PyArray1<u64>> {
        self.frame.id2.clone().into_pyarray(py).unbind()
    }
    /// The force on id1 by id2, normal plus tangential, (N, 3), in the file's force unit.
    #[getter]
    fn force(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        rows(py, &self.frame.force)
    }
    /// Its normal part (N, 3), when the file splits the force (None otherwise).
    #[getter]
    fn normal_force(&self, py: Python<'_>) -> Option<Py<PyArray2<f64>>> {
        self.frame.normal.as_deref().map(|n| rows(py, n))
    }
    /// Entries with zero force (neighbour pairs that do not touch), left out.
    #[getter]
    fn neighbour_pairs(&self) -> usize {
        self.frame.neighbour_pairs
    }
    fn __len__(&self) -> usize {
        self.frame.id1.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "ContactFrame(source={:?}, timestep={}, contacts={}, neighbour_pairs={})",
            self.frame.source,
            self.frame.timestep,
            self.frame.id1.len(),
            self.frame.neighbour_pairs
        )
    }
}

/// The column map of `columns`: "KEY=COLUMN,…" or {"KEY": "COLUMN"}, as `--contact-columns`.
fn column_map(columns: Option<&Bound<'_, PyAny>>) -> PyResult<ContactColumnMap> {
    let Some(c) = columns else {
        return Ok(ContactColumnMap::default());
    };
    let text = match c.extract::<String>() {
        Ok(s) => s,
        Err(_) => {
            let d = c.cast::<PyDict>().map_err(|_| {
                PyValueError::new_err("columns: give \"KEY=COLUMN,…\" or a dict {KEY: COLUMN}")
            })?;
            let mut items = Vec::new();
            for (k, v) in d.iter() {
                items.push(format!(
                    "{}={}",
                    k.extract::<String>()?,
                    v.extract::<String>()?
                ));
            }
            items.join(",")
        }
    };
    text.parse()
        .map_err(|e: String| PyValueError::new_err(spelled(format!("columns: {e}"))))
}

/// Every frame of the contact files `paths` (a path or a list), in file order; `columns` maps
/// keys to columns the files do not name after them.
#[pyfunction]
#[pyo3(signature = (paths, *, columns = None))]
pub(crate) fn read_contacts(
    py: Python<'_>,
    paths: &Bound<'_, PyAny>,
    columns: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PyContactFrame>> {
    let map = column_map(columns)?;
    let mut out = Vec::new();
    for path in paths_of(paths)? {
        let mut reader = ContactReader::open(&path, map.clone()).map_err(|e| dump_error(py, &e))?;
        while let Some(f) = reader.next_frame().map_err(|e| dump_error(py, &e))? {
            out.push(PyContactFrame { frame: Arc::new(f) });
        }
    }
    Ok(out)
}

/// 3 × 3 from xx yy zz xy xz yz.
fn matrix(py: Python<'_>, s: &Sym) -> Py<PyArray2<f64>> {
    let [xx, yy, zz, xy, xz, yz] = *s;
    rows(py, &[[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
}

/// The analysis of `frame` with the fabric and, given `contacts` (of the frame's timestep),
/// their load; the particles counted are those of `region`, the contacts those within
/// `tolerance` (without a contact file).
fn analyse_load(
    py: Python<'_>,
    frame: &PyFrame,
    contacts: Option<&PyContactFrame>,
    (tolerance, region, threads, voronoi): (f64, Option<&str>, Option<usize>, bool),
) -> PyResult<FrameAnalysis> {
    if let Some(c) = contacts {
        if c.frame.timestep != frame.frame.timestep {
            return Err(PyValueError::new_err(format!(
                "contacts: {} holds timestep {}, the frame ({}) timestep {}",
                c.frame.source, c.frame.timestep, frame.frame.source, frame.frame.timestep
            )));
        }
    }
    let region = match region {
        Some(r) => Some(
            r.parse()
                .map_err(|e| PyValueError::new_err(spelled(format!("region: {e}"))))?,
        ),
        None => None,
    };
    let settings = AnalysisSettings {
        contacts: ContactSettings { tolerance },
        region,
        fabric: true,
        contact_forces: contacts.is_some(),
        voronoi,
        ..Default::default()
    };
    settings
        .validate()
        .map_err(|e| PyValueError::new_err(spelled(e)))?;
    let f = frame.frame.clone();
    let c = contacts.map(|c| c.frame.clone());
    let a = interruptible(py, threads, |cancel| {
        FrameAnalysis::compute_with_contacts(&f, c.as_deref(), &settings, cancel)
    })?
    .map_err(analysis_error)?;
    warn_all(py, analysis_warnings(&a).iter().map(String::as_str))?;
    Ok(a)
}

/// The contact fabric after LAMMPS `compute fabric` (granpack's docs, Definitions): of the
/// contacts within `tolerance`, or of a contact file's frame with its force tensors.
#[pyclass(name = "Fabric", module = "granpack")]
pub(crate) struct PyFabric {
    tolerance: f64,
    region: Option<String>,
    threads: Option<usize>,
    result: Option<Fabric>,
}

#[pymethods]
impl PyFabric {
    #[new]
    #[pyo3(signature = (tolerance = 1e-6, region = None, threads = None))]
    fn new(tolerance: f64, region: Option<String>, threads: Option<usize>) -> Self {
        PyFabric {
            tolerance,
            region,
            threads,
            result: None,
        }
    }

    #[pyo3(signature = (frame, contacts = None))]
    fn compute<'py>(
        slf: Bound<'py, Self>,
        frame: &PyFrame,
        contacts: Option<&PyContactFrame>,
    ) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let query = {
            let me = slf.borrow();
            (me.tolerance, me.region.clone(), me.threads)
        };
        let query = (query.0, query.1.as_deref(), query.2, false);
        let a = analyse_load(py, frame, contacts, query)?;
        slf.borrow_mut().result = a.fabric;
        Ok(slf)
    }

    /// Contacts counted (a contact with one end outside the region counts ½).
    #[getter]
    fn contacts(&self) -> PyResult<f64> {
        Ok(self.get()?.contacts)
    }
    /// φ = ⟨n⊗n⟩, 3 × 3.
    #[getter]
    fn tensor(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        Ok(matrix(py, &self.get()?.fabric))
    }
    /// a_c = (15/2)(φ − I/3), LAMMPS `contact`.
    #[getter]
    fn contact_tensor(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        Ok(matrix(py, &self.get()?.contact_tensor))
    }
    /// LAMMPS `branch`.
    #[getter]
    fn branch_tensor(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        Ok(matrix(py, &self.get()?.branch_tensor))
    }
    /// LAMMPS `force/normal` (None without a contact file).
    #[getter]
    fn normal_force_tensor(&self, py: Python<'_>) -> PyResult<Option<Py<PyArray2<f64>>>> {
        Ok(self.get()?.normal_force_tensor.map(|t| matrix(py, &t)))
    }
    /// LAMMPS `force/tangential` (None without a contact file).
    #[getter]
    fn tangential_force_tensor(&self, py: Python<'_>) -> PyResult<Option<Py<PyArray2<f64>>>> {
        Ok(self.get()?.tangential_force_tensor.map(|t| matrix(py, &t)))
    }
    /// φ's eigenvalues, largest first.
    #[getter]
    fn principal_values(&self, py: Python<'_>) -> PyResult<Py<PyArray1<f64>>> {
        Ok(self
            .get()?
            .principal
            .values
            .to_vec()
            .into_pyarray(py)
            .unbind())
    }
    /// Row k: the unit axis of principal value k.
    #[getter]
    fn principal_axes(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        Ok(rows(py, &self.get()?.principal.axes))
    }
    /// The normals per solid angle over the isotropic density, in 18 bins of |n_z| from 0
    /// (horizontal) to 1 (vertical), equal solid angles.
    #[getter]
    fn orientation(&self, py: Python<'_>) -> PyResult<Py<PyArray1<f64>>> {
        Ok(self.get()?.orientation.to_vec().into_pyarray(py).unbind())
    }
    /// √((2/3) a_c:a_c).
    #[getter]
    fn anisotropy(&self) -> PyResult<f64> {
        Ok(self.get()?.anisotropy)
    }
    #[getter]
    fn branch_anisotropy(&self) -> PyResult<f64> {
        Ok(self.get()?.branch_anisotropy)
    }
}

impl PyFabric {
    fn get(&self) -> PyResult<&Fabric> {
        self.result.as_ref().ok_or_else(not_computed)
    }
}

/// What a contact file's forces add up to (granpack's docs, Definitions): the Love–Weber
/// stress over the region's volume or the periodic box's, its invariants, the force
/// distribution, the strong network and the force chains; each particle's stress over its
/// radical Voronoi cell with `voronoi=True`, else over its sphere.
#[pyclass(name = "Stress", module = "granpack")]
pub(crate) struct PyStress {
    region: Option<String>,
    voronoi: bool,
    threads: Option<usize>,
    result: Option<(LoadSummary, Vec<f64>, Vec<u32>)>,
}

#[pymethods]
impl PyStress {
    #[new]
    #[pyo3(signature = (region = None, voronoi = false, threads = None))]
    fn new(region: Option<String>, voronoi: bool, threads: Option<usize>) -> Self {
        PyStress {
            region,
            voronoi,
            threads,
            result: None,
        }
    }

    fn compute<'py>(
        slf: Bound<'py, Self>,
        frame: &PyFrame,
        contacts: &PyContactFrame,
    ) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let (region, threads, voronoi) = {
            let me = slf.borrow();
            (me.region.clone(), me.threads, me.voronoi)
        };
        let query = (0.0, region.as_deref(), threads, voronoi);
        let a = analyse_load(py, frame, Some(contacts), query)?;
        let particles = a.particles.load.unwrap_or_default();
        let load = a.load.expect("a contact frame gives a load");
        slf.borrow_mut().result = Some((load, particles.sigma1, particles.chain));
        Ok(slf)
    }

    /// σ, 3 × 3 (file force over file length²).
    #[getter]
    fn tensor(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        Ok(matrix(py, &self.get()?.0.stress))
    }
    /// The volume σ is over, and what it is.
    #[getter]
    fn volume(&self) -> PyResult<(f64, String)> {
        let l = &self.get()?.0;
        Ok((l.volume, l.volume_of.clone()))
    }
    /// p = tr σ / 3.
    #[getter]
    fn pressure(&self) -> PyResult<f64> {
        Ok(self.get()?.0.pressure)
    }
    /// q = √((3/2) s:s), s the deviator.
    #[getter]
    fn deviatoric_stress(&self) -> PyResult<f64> {
        Ok(self.get()?.0.deviatoric_stress)
    }
    #[getter]
    fn q_over_p(&self) -> PyResult<f64> {
        Ok(self.get()?.0.q_over_p)
    }
    #[getter]
    fn contacts(&self) -> PyResult<f64> {
        Ok(self.get()?.0.contacts)
    }
    #[getter]
    fn mean_normal_force(&self) -> PyResult<f64> {
        Ok(self.get()?.0.mean_normal_force)
    }
    /// P(f/⟨f⟩): {"bin_width", "density", "tail_beta", "tail_contacts", "tail_share"}.
    #[getter]
    fn force_distribution<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = &self.get()?.0.force_distribution;
        let out = PyDict::new(py);
        out.set_item("bin_width", d.bin_width)?;
        out.set_item("density", d.density.clone().into_pyarray(py))?;
        out.set_item("tail_beta", d.tail_beta)?;
        out.set_item("tail_contacts", d.tail_contacts)?;
        out.set_item("tail_share", d.tail_share)?;
        Ok(out)
    }
    /// The strong network (f_n > ⟨f_n⟩): its share of the contacts and of the force.
    #[getter]
    fn strong_contact_share(&self) -> PyResult<f64> {
        Ok(self.get()?.0.strong.contact_share)
    }
    #[getter]
    fn strong_force_share(&self) -> PyResult<f64> {
        Ok(self.get()?.0.strong.force_share)
    }
    /// What each particle's stress is over: "radical Voronoi cell" or "sphere".
    #[getter]
    fn particle_volume(&self) -> PyResult<&'static str> {
        Ok(self.get()?.0.particle_volume)
    }
    /// Each particle's largest principal stress over its `particle_volume` (file order).
    #[getter]
    fn sigma1(&self, py: Python<'_>) -> PyResult<Py<PyArray1<f64>>> {
        Ok(self.get()?.1.clone().into_pyarray(py).unbind())
    }
    /// Each particle's force chain, from 1 (0: none), file order.
    #[getter]
    fn chain(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u32>>> {
        Ok(self.get()?.2.clone().into_pyarray(py).unbind())
    }
    /// Chains by length: (length, count) rows.
    #[getter]
    fn chain_lengths(&self) -> PyResult<Vec<(usize, usize)>> {
        Ok(self.get()?.0.chains.lengths.clone())
    }
}

impl PyStress {
    fn get(&self) -> PyResult<&(LoadSummary, Vec<f64>, Vec<u32>)> {
        self.result.as_ref().ok_or_else(not_computed)
    }
}
