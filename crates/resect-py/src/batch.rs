//! Many central PnP problems at once: columnar numpy input (flat points and problem offsets), every problem
//! solved by the same entry points as one call (`estimate::solve_pnp`, `estimate::ransac_pnp`) on a rayon pool with the
//! GIL released, columnar output. A problem that fails gives its error text and never stops the batch.

use crate::camera::{try_directions_all, try_unproject_all, PyCamera};
use crate::convert::{points2_unchecked, points3_unchecked};
use crate::errors::InputError;
use crate::results::PyBatchColumns;
use crate::solve::{wang_zhao_options, WangZhaoArgs};
use nalgebra::{Vector2, Vector3};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyList;
use rayon::prelude::*;
use resect_core::camera::Camera;
use resect_core::estimate;
use resect_core::estimate::{Method, SolveOptions};
use resect_core::refine::LmOptions;
use resect_core::robust::RansacOptions;
use resect_core::{pose, Error, ErrorKind, Pose};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// How every problem of a batch is solved.
enum Task {
    /// `estimate::solve_pnp` with one method and its options.
    Direct(Method, Box<SolveOptions>),
    /// `estimate::ransac_pnp`; the seed of each problem replaces `options.seed`.
    Ransac(RansacOptions),
}

/// What a solved problem reports.
struct Row {
    pose: Pose,
    rms: f64,
    cost: f64,
    num_inliers: usize,
    converged: bool,
    ambiguous: bool,
    fit_ok: bool,
    warnings: String,
}

/// The text of a core error, prefixed with the name of the Python exception one call would raise.
fn error_text(e: &Error) -> String {
    let kind = match e.kind() {
        ErrorKind::Input => "InputError",
        ErrorKind::Degenerate => "DegenerateError",
        ErrorKind::NoSolution => "NoSolutionError",
    };
    format!("{kind}: {e}")
}

/// One problem, exactly as one `solve_pnp` or `ransac_pnp` call solves it.
fn solve_one(
    obj: &[Vector3<f64>],
    px: &[Vector2<f64>],
    camera: &Camera,
    task: &Task,
    seed: u64,
) -> Result<Row, String> {
    let input_error = |m: String| format!("InputError: {m}");
    match task {
        Task::Direct(method, options) => {
            // as `solve_pnp` gives them: the rays' directions, scaled by the solver where it reads them
            let directions = try_directions_all(camera, px).map_err(input_error)?;
            let s = estimate::solve_pnp(obj, &directions, *method, options, Some((camera, px)))
                .map_err(|e| error_text(&e))?;
            Ok(Row {
                pose: s.pose,
                rms: s.rms,
                cost: s.cost,
                num_inliers: obj.len(),
                converged: s.converged,
                ambiguous: s.ambiguous,
                fit_ok: s.fit_ok,
                warnings: s.warnings.join("; "),
            })
        }
        Task::Ransac(options) => {
            let bearings = try_unproject_all(camera, px).map_err(input_error)?;
            let options = RansacOptions {
                seed,
                ..options.clone()
            };
            let s = estimate::ransac_pnp(obj, &bearings, Some((camera, px)), &options)
                .map_err(|e| error_text(&e))?;
            let num_inliers = s.inliers.iter().filter(|&&b| b).count();
            Ok(Row {
                pose: s.pose,
                rms: s.rms,
                // 0.5 sum r^2 over the inliers, the cost of the direct path.
                cost: 0.5 * s.rms * s.rms * num_inliers as f64,
                num_inliers,
                converged: s.converged,
                ambiguous: false,
                fit_ok: s.fit_ok,
                warnings: s.warnings.join("; "),
            })
        }
    }
}

/// The columnar input, validated: problem `i` owns rows `offsets[i]..offsets[i + 1]`.
struct Problems {
    obj: Vec<Vector3<f64>>,
    px: Vec<Vector2<f64>>,
    offsets: Vec<usize>,
    camera_index: Vec<i64>,
    seeds: Vec<u64>,
}

impl Problems {
    fn len(&self) -> usize {
        self.camera_index.len()
    }

    /// Problem `i` solved, any panic of a solver caught and reported as that problem's error.
    fn solve(&self, i: usize, cameras: &[Camera], task: &Task) -> Result<Row, String> {
        let rows = self.offsets[i]..self.offsets[i + 1];
        let k = self.camera_index[i];
        let camera = usize::try_from(k)
            .ok()
            .and_then(|k| cameras.get(k))
            .ok_or_else(|| {
                format!(
                    "InputError: camera index {k} is not in the camera list of {} cameras",
                    cameras.len()
                )
            })?;
        let (obj, px) = (&self.obj[rows.clone()], &self.px[rows]);
        catch_unwind(AssertUnwindSafe(|| {
            solve_one(obj, px, camera, task, self.seeds[i])
        }))
        .unwrap_or_else(|_| {
            Err(format!(
                "internal error: the solver panicked on problem {i}"
            ))
        })
    }
}

fn offsets_from(offsets: &[i64], rows: usize) -> PyResult<Vec<usize>> {
    let bad = |msg: String| Err(InputError::new_err(msg));
    if offsets.first() != Some(&0) {
        return bad(
            "offsets must start with 0 (problem i owns rows offsets[i]..offsets[i+1])".into(),
        );
    }
    if offsets.windows(2).any(|w| w[1] < w[0]) {
        return bad("offsets must be non-decreasing".into());
    }
    let last = *offsets.last().expect("not empty");
    if last as usize != rows {
        return bad(format!(
            "offsets end at {last} but there are {rows} rows of points; the last offset must be the row count"
        ));
    }
    Ok(offsets.iter().map(|&o| o as usize).collect())
}

/// The most threads a batch may ask for: 256, or the machine's processors when it has more (starting thousands
/// of threads takes seconds and gains nothing).
fn max_threads() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .max(256)
}

/// Solve every problem on `threads` threads (the global pool when `None`).
fn solve_all(
    problems: &Problems,
    cameras: &[Camera],
    task: &Task,
    threads: Option<usize>,
) -> Result<Vec<Result<Row, String>>, String> {
    let run = || {
        (0..problems.len())
            .into_par_iter()
            .map(|i| problems.solve(i, cameras, task))
            .collect()
    };
    match threads {
        None => Ok(run()),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(|pool| pool.install(run))
            .map_err(|e| format!("cannot start {n} threads: {e}")),
    }
}

/// The results as columns (see the Python `solve_pnp_batch`).
fn columns(
    py: Python<'_>,
    rows: &[Result<Row, String>],
    problems: &Problems,
) -> PyResult<PyBatchColumns> {
    let p = rows.len();
    let nan = f64::NAN;
    let mut q = Array2::<f64>::from_elem((p, 4), nan);
    let mut t = Array2::<f64>::from_elem((p, 3), nan);
    let mut c = Array2::<f64>::from_elem((p, 3), nan);
    let mut rms = Array1::<f64>::from_elem(p, nan);
    let mut cost = Array1::<f64>::from_elem(p, nan);
    let mut num_inliers = Array1::<i64>::zeros(p);
    let mut converged = Array1::<bool>::from_elem(p, false);
    let mut ambiguous = Array1::<bool>::from_elem(p, false);
    let mut fit_ok = Array1::<bool>::from_elem(p, false);
    let mut warnings: Vec<&str> = vec![""; p];
    let mut errors: Vec<&str> = vec![""; p];
    for (i, r) in rows.iter().enumerate() {
        match r {
            Ok(r) => {
                let quat = pose::quaternion_from_matrix(&r.pose.rotation);
                let centre = r.pose.center();
                for k in 0..4 {
                    q[[i, k]] = quat[k];
                }
                for k in 0..3 {
                    t[[i, k]] = r.pose.translation[k];
                    c[[i, k]] = centre[k];
                }
                rms[i] = r.rms;
                cost[i] = r.cost;
                num_inliers[i] = r.num_inliers as i64;
                converged[i] = r.converged;
                ambiguous[i] = r.ambiguous;
                fit_ok[i] = r.fit_ok;
                warnings[i] = &r.warnings;
            }
            Err(e) => errors[i] = e,
        }
    }
    let num_points: Vec<i64> = problems
        .offsets
        .windows(2)
        .map(|w| (w[1] - w[0]) as i64)
        .collect();
    Ok(PyBatchColumns {
        quaternion: q.into_pyarray(py).unbind(),
        translation: t.into_pyarray(py).unbind(),
        center: c.into_pyarray(py).unbind(),
        rms: rms.into_pyarray(py).unbind(),
        cost: cost.into_pyarray(py).unbind(),
        num_points: num_points.into_pyarray(py).unbind(),
        num_inliers: num_inliers.into_pyarray(py).unbind(),
        converged: converged.into_pyarray(py).unbind(),
        ambiguous: ambiguous.into_pyarray(py).unbind(),
        fit_ok: fit_ok.into_pyarray(py).unbind(),
        warnings: PyList::new(py, warnings)?.unbind(),
        error: PyList::new(py, errors)?.unbind(),
    })
}

/// The RANSAC options as the Python layer passes them: a `resect.batch.RansacOptions` (checked there), read by
/// attribute name.
#[derive(FromPyObject)]
pub struct RansacArgs {
    threshold_px: f64,
    confidence: f64,
    max_iterations: usize,
    min_iterations: usize,
}

/// Solve many problems in parallel; see the Python `resect.solve_pnp_batch`.
#[pyfunction]
#[pyo3(signature = (object_points, image_points, offsets, camera_index, cameras, seeds, method, threads, refine, max_iterations, noise_sigma_px, ambiguity_significance, wang_zhao=None, ransac=None))]
pub fn solve_pnp_batch<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    image_points: PyReadonlyArray2<'py, f64>,
    offsets: PyReadonlyArray1<'py, i64>,
    camera_index: PyReadonlyArray1<'py, i64>,
    cameras: Vec<PyRef<'py, PyCamera>>,
    seeds: PyReadonlyArray1<'py, u64>,
    method: &str,
    threads: Option<usize>,
    refine: bool,
    max_iterations: usize,
    noise_sigma_px: Option<f64>,
    ambiguity_significance: f64,
    wang_zhao: Option<WangZhaoArgs>,
    ransac: Option<RansacArgs>,
) -> PyResult<PyBatchColumns> {
    crate::errors::guard(|| {
        let obj = points3_unchecked(&object_points, "object_points")?;
        let px = points2_unchecked(&image_points, "image_points")?;
        if obj.len() != px.len() {
            return Err(crate::convert::length_mismatch(
                format!(
                    "object_points has {} rows but image_points has {}",
                    obj.len(),
                    px.len()
                ),
                "image_points",
                px.len(),
                "object_points",
                obj.len(),
            ));
        }
        let offsets = offsets_from(&offsets.as_array().to_vec(), obj.len())?;
        let camera_index = camera_index.as_array().to_vec();
        let seeds = seeds.as_array().to_vec();
        let p = offsets.len() - 1;
        if camera_index.len() != p || seeds.len() != p {
            return Err(InputError::new_err(format!(
                "{p} problems (offsets) but {} camera indices and {} seeds",
                camera_index.len(),
                seeds.len()
            )));
        }
        if let Some(n) = threads {
            let most = max_threads();
            if n == 0 || n > most {
                return Err(InputError::new_err(format!(
                    "threads must be between 1 and {most} (or None for all cores), got {n}"
                )));
            }
        }
        let task = match (method, ransac) {
            ("ransac", Some(r)) => Task::Ransac(crate::robust::options(
                r.threshold_px,
                r.confidence,
                r.max_iterations,
                r.min_iterations,
                0,
                None,
            )),
            ("ransac", None) => return Err(InputError::new_err("method ransac needs its options")),
            (name, _) => Task::Direct(
                Method::from_name(name).map_err(crate::convert::to_py_err)?,
                Box::new(SolveOptions {
                    refine,
                    lm: LmOptions {
                        max_iterations,
                        ..LmOptions::default()
                    },
                    noise_sigma: noise_sigma_px,
                    ambiguity_significance,
                    wang_zhao: wang_zhao.map(wang_zhao_options).unwrap_or_default(),
                    ..SolveOptions::default()
                }),
            ),
        };
        let cams: Vec<Camera> = cameras.iter().map(|c| c.inner).collect();
        let problems = Problems {
            obj,
            px,
            offsets,
            camera_index,
            seeds,
        };
        let rows = py
            .detach(|| solve_all(&problems, &cams, &task, threads))
            .map_err(InputError::new_err)?;
        columns(py, &rows, &problems)
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_pnp_batch, m)?)?;
    Ok(())
}
