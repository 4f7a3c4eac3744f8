//! Sequences of frames: `track_pnp` (offline and online over a list) and `PoseTracker` (online, one frame at a
//! time) of resect_core::sequence, with the GIL released around the core.

use crate::camera::{directions_all, PyCamera};
use crate::convert::{check_rows, points2, points3, to_py_err};
use crate::robust::options as ransac_options;
use crate::solve::solution_result;
use nalgebra::{Vector2, Vector3};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use resect_core::camera::{Camera, Rays};
use resect_core::estimate::SolveOptions;
use resect_core::sequence::{
    track_offline, track_online, FrameError, FrameInput, Observed, ProcessNoise, SequenceOptions,
    Tracker,
};

/// The poses of a sequence, None where a frame has none.
type Tracked = Vec<Option<Py<PyAny>>>;

/// One frame's arrays read and checked: with its bearings through a camera, or the rays of a device.
struct FrameArrays {
    points: Vec<Vector3<f64>>,
    pixels: Vec<Vector2<f64>>,
    bearings: Vec<Vector3<f64>>,
    rays: Option<Rays>,
}

/// One frame of a generalized device: object points, ray origins, ray directions.
type RayFrame<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);

/// `e` with its message prefixed by the frame.
fn in_frame(e: PyErr, index: usize) -> PyErr {
    Python::attach(|py| {
        let message = format!("frames[{index}]: {}", e.value(py));
        let _ = e.value(py).setattr("args", (message,));
    });
    e
}

fn read_ray_frame(frame: &RayFrame<'_>, index: usize) -> PyResult<FrameArrays> {
    let named = |e: PyErr| in_frame(e, index);
    let points = points3(&frame.0, "object_points").map_err(named)?;
    let rays = Rays::new(
        points3(&frame.1, "origins").map_err(named)?,
        points3(&frame.2, "directions").map_err(named)?,
    )
    .map_err(|e| named(to_py_err(e)))?;
    check_rows(points.len(), rays.origins.len()).map_err(named)?;
    Ok(FrameArrays {
        points,
        pixels: Vec::new(),
        bearings: Vec::new(),
        rays: Some(rays),
    })
}

/// The error of frame `index` as the exception of its kind, its message prefixed with the frame.
fn frame_err(e: FrameError) -> PyErr {
    let err = to_py_err(e.error);
    Python::attach(|py| {
        let message = format!("frames[{}]: {}", e.index, err.value(py));
        let _ = err.value(py).setattr("args", (message,));
        let _ = err.value(py).setattr("frame", e.index);
    });
    err
}

fn read_frame(
    object_points: &PyReadonlyArray2<'_, f64>,
    image_points: &PyReadonlyArray2<'_, f64>,
    camera: &PyCamera,
    index: usize,
) -> PyResult<FrameArrays> {
    let named = |e: PyErr| in_frame(e, index);
    let points = points3(object_points, "object_points").map_err(named)?;
    let pixels = points2(image_points, "image_points").map_err(named)?;
    check_rows(points.len(), pixels.len()).map_err(named)?;
    let bearings = directions_all(&camera.inner, &pixels).map_err(named)?;
    Ok(FrameArrays {
        points,
        pixels,
        bearings,
        rays: None,
    })
}

/// One frame as the core takes it: its rays, or its pixels through `cam`.
fn input_of<'a>(a: &'a FrameArrays, cam: Option<&'a Camera>, time: f64) -> FrameInput<'a> {
    let observed = match (&a.rays, cam) {
        (Some(rays), _) => Observed::Rays(rays),
        (None, camera) => Observed::Central {
            bearings: &a.bearings,
            camera: camera.map(|c| (c, &a.pixels[..])),
        },
    };
    FrameInput {
        object_points: &a.points,
        observed,
        time,
    }
}

/// The frames as the core takes them.
fn inputs_of<'a>(
    arrays: &'a [Option<FrameArrays>],
    cam: Option<&'a Camera>,
    times: Option<&[f64]>,
) -> Vec<Option<FrameInput<'a>>> {
    arrays
        .iter()
        .enumerate()
        .map(|(k, a)| {
            a.as_ref()
                .map(|a| input_of(a, cam, times.map_or(k as f64, |t| t[k])))
        })
        .collect()
}

/// The poses of the frames' arrays by `mode`.
fn tracked(
    py: Python<'_>,
    arrays: &[Option<FrameArrays>],
    cam: Option<&Camera>,
    mode: &str,
    times: Option<&[f64]>,
    options: &SequenceOptions,
    lag: usize,
) -> PyResult<Tracked> {
    let solutions = match mode {
        "offline" => {
            py.detach(|| track_offline(&inputs_of(arrays, cam, times), options))
                .map_err(frame_err)?
                .frames
        }
        _ => py
            .detach(|| track_online(&inputs_of(arrays, cam, times), options, lag))
            .map_err(frame_err)?,
    };
    solutions
        .iter()
        .map(|s| s.as_ref().map(|s| solution_result(py, s)).transpose())
        .collect()
}

/// The options of a sequence from the binding's arguments.
#[allow(clippy::too_many_arguments)]
fn sequence_options(
    process_noise: Option<(f64, f64)>,
    noise_sigma_px: Option<f64>,
    ambiguity_significance: f64,
    ransac: Option<(f64, f64, usize, u64)>,
) -> SequenceOptions {
    SequenceOptions {
        process_noise: process_noise.map(|(angular, position)| ProcessNoise { angular, position }),
        solve: SolveOptions {
            noise_sigma: noise_sigma_px,
            ..SolveOptions::default()
        },
        ransac: ransac.map(|(threshold, confidence, max_iterations, seed)| {
            ransac_options(threshold, confidence, max_iterations, 0, seed, None)
        }),
        ambiguity_significance,
    }
}

/// The poses of a sequence: `frames` a list of `(object_points, image_points)` pairs or None; returns the poses,
/// None where a frame has none.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (frames, camera, mode, times, process_noise, noise_sigma_px, ambiguity_significance, ransac, lag=0))]
pub fn track_pnp<'py>(
    py: Python<'py>,
    frames: Vec<Option<(PyReadonlyArray2<'py, f64>, PyReadonlyArray2<'py, f64>)>>,
    camera: PyRef<'py, PyCamera>,
    mode: &str,
    times: Option<Vec<f64>>,
    process_noise: Option<(f64, f64)>,
    noise_sigma_px: Option<f64>,
    ambiguity_significance: f64,
    ransac: Option<(f64, f64, usize, u64)>,
    lag: usize,
) -> PyResult<Tracked> {
    crate::errors::guard(|| {
        let arrays: Vec<Option<FrameArrays>> = frames
            .iter()
            .enumerate()
            .map(|(k, f)| {
                f.as_ref()
                    .map(|(o, i)| read_frame(o, i, &camera, k))
                    .transpose()
            })
            .collect::<PyResult<_>>()?;
        let options = sequence_options(
            process_noise,
            noise_sigma_px,
            ambiguity_significance,
            ransac,
        );
        let cam = camera.inner;
        tracked(
            py,
            &arrays,
            Some(&cam),
            mode,
            times.as_deref(),
            &options,
            lag,
        )
    })
}

/// The poses of a generalized device's sequence: `frames` a list of `(object_points, origins, directions)` or
/// None.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (frames, mode, times, process_noise, noise_sigma_rad, ambiguity_significance, ransac, lag=0))]
pub fn track_gpnp<'py>(
    py: Python<'py>,
    frames: Vec<Option<RayFrame<'py>>>,
    mode: &str,
    times: Option<Vec<f64>>,
    process_noise: Option<(f64, f64)>,
    noise_sigma_rad: Option<f64>,
    ambiguity_significance: f64,
    ransac: Option<(f64, f64, usize, u64)>,
    lag: usize,
) -> PyResult<Tracked> {
    crate::errors::guard(|| {
        let arrays: Vec<Option<FrameArrays>> = frames
            .iter()
            .enumerate()
            .map(|(k, f)| f.as_ref().map(|f| read_ray_frame(f, k)).transpose())
            .collect::<PyResult<_>>()?;
        let options = sequence_options(
            process_noise,
            noise_sigma_rad,
            ambiguity_significance,
            ransac,
        );
        tracked(py, &arrays, None, mode, times.as_deref(), &options, lag)
    })
}

/// The online tracker.
#[pyclass(name = "_PoseTracker", module = "resect._resect", unsendable)]
pub struct PyPoseTracker {
    tracker: Tracker,
    /// The camera; none for a generalized device (rays).
    camera: Option<Camera>,
    frames: usize,
}

#[pymethods]
impl PyPoseTracker {
    #[new]
    #[pyo3(signature = (camera, process_noise, noise_sigma_px, ambiguity_significance, ransac, lag=0))]
    fn new(
        camera: Option<PyRef<'_, PyCamera>>,
        process_noise: Option<(f64, f64)>,
        noise_sigma_px: Option<f64>,
        ambiguity_significance: f64,
        ransac: Option<(f64, f64, usize, u64)>,
        lag: usize,
    ) -> PyResult<Self> {
        let options = sequence_options(
            process_noise,
            noise_sigma_px,
            ambiguity_significance,
            ransac,
        );
        let tracker = Tracker::new(options, lag).map_err(to_py_err)?;
        Ok(Self {
            tracker,
            camera: camera.map(|c| c.inner),
            frames: 0,
        })
    }

    /// The pose of the next frame (None when the frame has none); `time` defaults to the frame's number. With a
    /// camera, `observations` is the (N, 2) pixels; without, the rays' (origins, directions).
    #[pyo3(signature = (object_points, observations, time=None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        object_points: PyReadonlyArray2<'py, f64>,
        observations: &Bound<'py, PyAny>,
        time: Option<f64>,
    ) -> PyResult<Option<Py<PyAny>>> {
        crate::errors::guard(|| {
            let index = self.frames;
            self.frames += 1;
            let a = match &self.camera {
                Some(camera) => {
                    let pixels: PyReadonlyArray2<'py, f64> = observations.extract()?;
                    read_frame(&object_points, &pixels, &PyCamera { inner: *camera }, index)?
                }
                None => {
                    let (origins, directions): (
                        PyReadonlyArray2<'py, f64>,
                        PyReadonlyArray2<'py, f64>,
                    ) = observations.extract()?;
                    read_ray_frame(&(object_points, origins, directions), index)?
                }
            };
            let input = input_of(&a, self.camera.as_ref(), time.unwrap_or(index as f64));
            let found = self.tracker.update(index, &input).map_err(frame_err)?;
            found
                .as_ref()
                .map(|(_, s)| solution_result(py, s))
                .transpose()
        })
    }

    /// A frame without observations: the motion carries on.
    fn skip(&mut self) {
        self.frames += 1;
    }

    /// The poses held back by the lag, oldest first, as (frame, pose) pairs.
    fn finish(&mut self, py: Python<'_>) -> PyResult<Vec<(usize, Py<PyAny>)>> {
        self.tracker
            .finish()
            .iter()
            .map(|(k, s)| Ok((*k, solution_result(py, s)?)))
            .collect()
    }

    /// Forget the motion: the next frame starts the track anew.
    fn reset(&mut self) {
        self.tracker.reset();
    }

    /// The frames given so far.
    #[getter]
    fn frames(&self) -> usize {
        self.frames
    }
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(track_pnp, m)?)?;
    m.add_function(wrap_pyfunction!(track_gpnp, m)?)?;
    m.add_class::<PyPoseTracker>()?;
    Ok(())
}
