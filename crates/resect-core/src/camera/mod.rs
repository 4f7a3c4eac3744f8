//! Camera models: pixels <-> unit bearing vectors in the camera frame (x right, y down, z forward).
//!
//! Solvers never see pixels: a camera model turns pixels into bearings (`unproject`) and points of the camera
//! frame into pixels (`project`, with the Jacobian for refinement). Pixel origin: the centre of the top-left pixel.
//!
//! Models: [`Pinhole`]; [`OpenCv`] (radial-tangential with rational, thin prism and tilt terms, as
//! `cv2.projectPoints` with up to 14 coefficients); [`Fisheye`] (Kannala-Brandt, as `cv2.fisheye` and COLMAP's
//! OPENCV_FISHEYE and its special cases); [`Photogrammetric`] (the crane paper's metric camera: f, pixel size and
//! principal point in mm, Heikkilae / Brown distortion); [`Fov`] (Devernay-Faugeras, COLMAP's FOV); [`Division`]
//! (Fitzgibbon's division model, COLMAP's and PoseLib's DIVISION); [`ThinPrismFisheye`] and
//! [`RadTanThinPrismFisheye`] (COLMAP's THIN_PRISM_FISHEYE and RAD_TAN_THIN_PRISM_FISHEYE); [`Eucm`] (the
//! enhanced unified model, COLMAP's EUCM). Each is one file that declares
//! everything about itself ([`ModelSpec`], see [`registry`]) and one line of the `models!` list below, from which
//! the [`Model`] enum and its static dispatch, [`MODELS`] and [`COLMAP_MODELS`] are derived. [`Camera`] wraps any
//! of them with an optional image size, validation, the generic constructor [`Camera::from_params`] and the
//! COLMAP constructors; [`Rig`] turns pixels of several cameras into [`Rays`]; [`RayMap`] is the
//! two-surface ray model of a generalized device (Chen & Chang 2004, Section 6.1), and [`catadioptric`] a simulated
//! non-central catadioptric device.
//!
//! Unprojection through a distortion is iterative (Newton, [`BrownDistortion::undistort`]) and returns only the
//! preimage on the branch of the distortion that contains the image centre; where there is none it reports
//! [`UnprojectError::NoConvergence`] rather than a folded-over bearing. A [`Camera`] unprojects its pixels in
//! batches ([`UnprojectAll`]): what a model needs for that is computed once, when the camera is made (the disc on
//! which a distortion is invertible, [`BrownDistortion::invertible_radius`]), a few Newton steps serve eight points
//! at a time, and only a point that does not settle inside that disc goes to the per-point solver.

use crate::error::{Error, Result};
use nalgebra::{Matrix2x3, Vector2, Vector3};

pub mod catadioptric;
pub mod distortion;
pub mod equidistant;
pub mod generalized;
mod invert;
mod lanes;
pub mod raymap;
pub mod registry;
pub mod rig;

pub use distortion::BrownDistortion;
pub use generalized::Rays;
pub use raymap::{PixelRect, RayMap};
pub use registry::{Colmap, ModelInfo, ModelSpec, Positive, Source};
pub use rig::Rig;

/// Why a pixel could not be turned into a bearing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UnprojectError {
    /// A pixel coordinate or camera parameter is not finite.
    NotFinite,
    /// The iterative undistortion did not converge (the distortion is not invertible there).
    NoConvergence,
}

/// A central camera model.
pub trait CameraModel {
    /// The pixel of a point given in the camera frame, or `None` where the model cannot image it (behind the
    /// camera, or outside the domain where the distortion is valid).
    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>>;

    /// The pixel and its Jacobian with respect to the camera-frame point (2 x 3).
    fn project_with_jacobian(&self, point: &Vector3<f64>)
        -> Option<(Vector2<f64>, Matrix2x3<f64>)>;

    /// The unit bearing of a pixel.
    fn unproject(&self, pixel: &Vector2<f64>) -> std::result::Result<Vector3<f64>, UnprojectError>;

    /// The model as a plain [`Pinhole`] when it is one (no distortion), so that the refinement can run a loop
    /// specialized to it; `None` by default.
    fn as_pinhole(&self) -> Option<Pinhole> {
        None
    }

    /// The image's size when the model knows it (the verdict on pixels far outside the image reads it); `None`
    /// by default.
    fn image_size(&self) -> Option<ImageSize> {
        None
    }
}

/// The unprojection of many pixels of one camera ([`Camera::unproject_all`]), with what the model needs for it
/// computed once per camera ([`UnprojectAll::prepare`], when the [`Camera`] is made).
pub trait UnprojectAll: CameraModel {
    /// What [`UnprojectAll::prepare`] computes (`()` when nothing).
    type Prepared: Copy + std::fmt::Debug + PartialEq;

    /// The part computed once per camera (e.g. the radius up to which a distortion is invertible).
    fn prepare(&self) -> Self::Prepared;

    /// The unit bearing of every pixel, or the index of the first that has none and why: for every pixel what
    /// [`checked_unproject`] gives, to rounding.
    fn unproject_all(
        &self,
        prepared: &Self::Prepared,
        pixels: &[Vector2<f64>],
    ) -> std::result::Result<Vec<Vector3<f64>>, (usize, UnprojectError)>;
}

/// [`CameraModel::unproject`] of one pixel, refused as `NotFinite` when the bearing is not a finite unit vector (a
/// pixel so far out that its normalized coordinates overflow).
pub fn checked_unproject<M: CameraModel + ?Sized>(
    model: &M,
    pixel: &Vector2<f64>,
) -> std::result::Result<Vector3<f64>, UnprojectError> {
    model.unproject(pixel).and_then(checked_bearing)
}

/// A bearing as [`checked_unproject`] accepts it: a finite unit vector, else `NotFinite`.
fn checked_bearing(bearing: Vector3<f64>) -> std::result::Result<Vector3<f64>, UnprojectError> {
    if bearing.iter().all(|v| v.is_finite()) && (bearing.norm() - 1.0).abs() < 1e-9 {
        Ok(bearing)
    } else {
        Err(UnprojectError::NotFinite)
    }
}

/// The bearings of `pixels` from a batched solver's: `fast` holds one per pixel, and `unsettled` the indices
/// (increasing) of the pixels it left, whose bearings are taken from the model's [`checked_unproject`]; the first
/// pixel with no bearing stops it.
fn with_fallback<M: CameraModel>(
    model: &M,
    pixels: &[Vector2<f64>],
    (mut fast, unsettled): (Vec<Vector3<f64>>, Vec<usize>),
) -> std::result::Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
    for i in unsettled {
        fast[i] = checked_unproject(model, &pixels[i]).map_err(|e| (i, e))?;
    }
    Ok(fast)
}

/// Every pixel left to the model's [`checked_unproject`] (for [`with_fallback`]).
fn none_settled(n: usize) -> (Vec<Vector3<f64>>, Vec<usize>) {
    (vec![Vector3::zeros(); n], (0..n).collect())
}

/// Image size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageSize {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
}

/// The registry of camera models: from one `module::Type` line per model (the model's file, and its type, which
/// implements [`CameraModel`] and [`ModelSpec`]) it declares the module, the [`Model`] enum with its static
/// dispatch, [`MODELS`] and [`COLMAP_MODELS`].
macro_rules! models {
    ($($module:ident :: $model:ident),+ $(,)?) => {
        $(
            pub mod $module;
            pub use $module::$model;
        )+

        /// One of the camera models (one variant per registered model, named as its type).
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum Model {
            $(
                #[doc = concat!("[`", stringify!($model), "`].")]
                $model($model),
            )+
        }

        $(
            impl From<$model> for Model {
                fn from(model: $model) -> Self {
                    Model::$model(model)
                }
            }
        )+

        impl CameraModel for Model {
            #[inline]
            fn as_pinhole(&self) -> Option<Pinhole> {
                match self {
                    $(Model::$model(m) => m.as_pinhole(),)+
                }
            }

            #[inline]
            fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
                match self {
                    $(Model::$model(m) => m.project(point),)+
                }
            }

            #[inline]
            fn project_with_jacobian(
                &self,
                point: &Vector3<f64>,
            ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
                match self {
                    $(Model::$model(m) => m.project_with_jacobian(point),)+
                }
            }

            #[inline]
            fn unproject(
                &self,
                pixel: &Vector2<f64>,
            ) -> std::result::Result<Vector3<f64>, UnprojectError> {
                match self {
                    $(Model::$model(m) => m.unproject(pixel),)+
                }
            }
        }

        /// What each model's batched unprojection computed once ([`UnprojectAll::Prepared`]).
        #[derive(Debug, Clone, Copy, PartialEq)]
        enum Prepared {
            $($model(<$model as UnprojectAll>::Prepared),)+
        }

        impl Model {
            /// [`UnprojectAll::prepare`].
            fn prepare(&self) -> Prepared {
                match self {
                    $(Model::$model(m) => Prepared::$model(m.prepare()),)+
                }
            }

            /// [`UnprojectAll::unproject_all`] with what [`Model::prepare`] computed for this model.
            fn unproject_all(
                &self,
                prepared: &Prepared,
                pixels: &[Vector2<f64>],
            ) -> std::result::Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
                match (self, prepared) {
                    $((Model::$model(m), Prepared::$model(p)) => m.unproject_all(p, pixels),)+
                    // prepared for another model: prepared anew
                    _ => self.unproject_all(&self.prepare(), pixels),
                }
            }
        }

        /// Every registered model's declarations, in the order of registration.
        pub const MODELS: &[ModelInfo] = &[$(ModelInfo::of::<$model>()),+];

        impl Model {
            /// The registered model of that name from its parameters ([`ModelSpec::from_params`]); `None` when
            /// no model has that name.
            fn from_params(name: &str, params: &[f64]) -> Option<Result<Self>> {
                $(
                    if name == <$model as ModelSpec>::NAME {
                        return Some(<$model as ModelSpec>::from_params(params).map(Model::$model));
                    }
                )+
                None
            }

            /// The model's declarations.
            pub fn info(&self) -> ModelInfo {
                match self {
                    $(Model::$model(_) => ModelInfo::of::<$model>(),)+
                }
            }

            /// [`ModelSpec::params`].
            pub fn params(&self) -> Vec<f64> {
                match self {
                    $(Model::$model(m) => m.params(),)+
                }
            }

            /// [`ModelSpec::own_image_size`].
            pub fn own_image_size(&self) -> Option<ImageSize> {
                match self {
                    $(Model::$model(m) => m.own_image_size(),)+
                }
            }
        }

        const COLMAP_COUNT: usize = 0 $(+ <$model as ModelSpec>::COLMAP.len())+;

        /// The COLMAP camera models [`Camera::colmap`] accepts, with their parameters: those of every
        /// registered model, in the order of registration.
        pub const COLMAP_MODELS: [(&str, &[&str]); COLMAP_COUNT] = {
            let mut all: [(&str, &[&str]); COLMAP_COUNT] = [("", &[]); COLMAP_COUNT];
            let mut i = 0;
            $(
                let forms = <$model as ModelSpec>::COLMAP;
                let mut j = 0;
                while j < forms.len() {
                    all[i] = (forms[j].name, forms[j].params);
                    i += 1;
                    j += 1;
                }
            )+
            all
        };
    };
}

// The camera models: one line each.
models! {
    pinhole::Pinhole,
    opencv::OpenCv,
    fisheye::Fisheye,
    photogrammetric::Photogrammetric,
    fov::Fov,
    division::Division,
    thin_prism_fisheye::ThinPrismFisheye,
    rad_tan_thin_prism_fisheye::RadTanThinPrismFisheye,
    eucm::Eucm,
}

/// The declarations of the registered model of that name, or an error that lists the registered models.
pub fn model_info(name: &str) -> Result<&'static ModelInfo> {
    MODELS.iter().find(|m| m.name == name).ok_or_else(|| {
        let known: Vec<&str> = MODELS.iter().map(|m| m.name).collect();
        Error::InvalidInput(format!(
            "unknown camera model '{name}'; the models are: {}",
            known.join(", ")
        ))
    })
}

/// A COLMAP model of a registered model, by COLMAP's name (upper case).
fn colmap_model(name: &str) -> Option<&'static Colmap> {
    MODELS
        .iter()
        .flat_map(|m| m.colmap)
        .find(|form| form.name == name)
}

/// A calibrated camera: one of the models and, optionally, its image size (always known for the
/// photogrammetric model, whose size is part of the model).
///
/// Every constructor validates its parameters ([`Camera::validate`]). Pixels follow OpenCV's convention (origin
/// at the centre of the top-left pixel); [`Camera::colmap`] converts COLMAP's principal point to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    model: Model,
    image_size: Option<ImageSize>,
    /// The model's once-per-camera part of [`Camera::unproject_all`].
    prepared: Prepared,
}

impl Camera {
    /// A validated camera of any model, with an optional image size. For a model whose image size is its own
    /// (photogrammetric) the size is the model's, and a different `image_size` is an error.
    pub fn new(model: Model, image_size: Option<ImageSize>) -> Result<Self> {
        let image_size = match (model.own_image_size(), image_size) {
            (Some(own), given) => {
                if given.is_some_and(|s| s != own) {
                    return Err(Error::InvalidInput(format!(
                        "the {} camera is {} x {} px; an image size of {} x {} px contradicts it",
                        model.info().name,
                        own.width,
                        own.height,
                        given.map_or(0, |s| s.width),
                        given.map_or(0, |s| s.height)
                    )));
                }
                Some(own)
            }
            (None, given) => given,
        };
        let camera = Self {
            model,
            image_size,
            prepared: model.prepare(),
        };
        camera.validate()?;
        Ok(camera)
    }

    /// A validated camera of the registered model `name` ([`MODELS`]) from its parameters in the order of its
    /// [`ModelInfo::params`] (pixels in our convention), with an optional image size: the generic constructor
    /// behind every other.
    pub fn from_params(name: &str, params: &[f64], image_size: Option<ImageSize>) -> Result<Self> {
        let info = model_info(name)?;
        if params.len() != info.params.len() {
            return Err(registry::wrong_count(info.name, info.params, params.len()));
        }
        if let Some((param, &value)) = info.params.iter().zip(params).find(|(_, v)| !v.is_finite())
        {
            return Err(registry::not_finite(info.name, param, value));
        }
        let model = Model::from_params(info.name, params).expect("a registered model")?;
        Self::new(model, image_size)
    }

    /// A pinhole camera (pixels): `u = fx x/z + skew y/z + cx`, `v = fy y/z + cy`.
    pub fn pinhole(fx: f64, fy: f64, cx: f64, cy: f64, skew: f64) -> Result<Self> {
        Self::new(
            Model::Pinhole(Pinhole {
                fx,
                fy,
                cx,
                cy,
                skew,
            }),
            None,
        )
    }

    /// An OpenCV camera (no skew) with `dist` = k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [τx τy]]]] as in
    /// `cv2.projectPoints` (4, 5, 8, 12 or 14 coefficients).
    pub fn opencv(fx: f64, fy: f64, cx: f64, cy: f64, dist: &[f64]) -> Result<Self> {
        let model = OpenCv::from_dist(fx, fy, cx, cy, dist).ok_or_else(|| {
            Error::InvalidInput(format!(
                "OpenCV distortion takes 4, 5, 8, 12 or 14 coefficients (k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 \
                 s4 [tau_x tau_y]]]]), got {}",
                dist.len()
            ))
        })?;
        Self::new(Model::OpenCv(model), None)
    }

    /// A Kannala-Brandt fisheye camera (OpenCV `cv::fisheye` without skew, COLMAP OPENCV_FISHEYE).
    pub fn fisheye(fx: f64, fy: f64, cx: f64, cy: f64, k: [f64; 4]) -> Result<Self> {
        Self::new(Model::Fisheye(Fisheye::new(fx, fy, cx, cy, k)), None)
    }

    /// A photogrammetric metric camera; its image size is the model's.
    pub fn photogrammetric(model: Photogrammetric) -> Result<Self> {
        Self::new(Model::Photogrammetric(model), None)
    }

    /// A camera from a COLMAP `cameras.txt` model name and parameter list, in COLMAP's order: every model of
    /// [`COLMAP_MODELS`] (COLMAP's perspective models: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV,
    /// FULL_OPENCV, OPENCV_FISHEYE, SIMPLE_RADIAL_FISHEYE, RADIAL_FISHEYE, SIMPLE_FISHEYE, FISHEYE, FOV,
    /// SIMPLE_DIVISION, DIVISION, THIN_PRISM_FISHEYE, RAD_TAN_THIN_PRISM_FISHEYE, EUCM).
    ///
    /// `cx, cy` are given in COLMAP's pixel convention (origin at the corner of the top-left pixel) and are
    /// converted to ours (origin at its centre) by subtracting 0.5; [`Camera::params`] then reports the converted
    /// values and [`Camera::to_colmap`] converts back. The names are matched without regard to case.
    pub fn colmap(model: &str, params: &[f64], width: u32, height: u32) -> Result<Self> {
        let name = model.trim().to_ascii_uppercase();
        let Some(form) = colmap_model(&name) else {
            let known: Vec<&str> = COLMAP_MODELS.iter().map(|(n, _)| *n).collect();
            return Err(Error::InvalidInput(format!(
                "unknown COLMAP camera model '{model}'; supported models: {}",
                known.join(", ")
            )));
        };
        if params.len() != form.params.len() {
            return Err(Error::InvalidInput(format!(
                "COLMAP model {} takes {} parameters ({}), got {}",
                form.name,
                form.params.len(),
                form.params.join(", "),
                params.len()
            )));
        }
        let owner = MODELS
            .iter()
            .find(|m| m.colmap.contains(form))
            .expect("a COLMAP model of a registered model");
        let model =
            Model::from_params(owner.name, &form.to_ours(params)).expect("a registered model")?;
        Self::new(model, Some(ImageSize { width, height }))
    }

    /// The COLMAP model name and parameters of this camera (COLMAP's pixel convention, cx and cy + 0.5): the
    /// first of its model's written COLMAP models ([`Colmap::written`]) that holds it exactly, or `None` when
    /// there is none (skew, photogrammetric).
    pub fn to_colmap(&self) -> Option<(&'static str, Vec<f64>)> {
        let params = self.params();
        self.model
            .info()
            .colmap
            .iter()
            .filter(|form| form.written)
            .find_map(|form| form.from_ours(&params).map(|p| (form.name, p)))
    }

    /// This camera with an image size; for the photogrammetric model only its own size is accepted.
    pub fn with_image_size(self, width: u32, height: u32) -> Result<Self> {
        Self::new(self.model, Some(ImageSize { width, height }))
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The image size, if known.
    pub fn image_size(&self) -> Option<ImageSize> {
        self.image_size
    }

    /// The unit bearing of every pixel, or the index of the first that has none and why: the model's batched
    /// unprojection ([`UnprojectAll`]), the same bearings and errors as [`checked_unproject`] of each pixel (to
    /// rounding). A model without distortion is unprojected as a pinhole.
    pub fn unproject_all(
        &self,
        pixels: &[Vector2<f64>],
    ) -> std::result::Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        self.model.unproject_all(&self.prepared, pixels)
    }

    /// The direction of every pixel's ray, for a solver that scales its bearings itself
    /// ([`crate::estimate::solve_pnp_all`]): through a pinhole `(x, y, 1)` in normalized image coordinates (no square
    /// root or division per pixel), through any other model (or a pixel so far out that `x^2 + y^2` overflows) the
    /// unit bearing of [`Camera::unproject_all`].
    pub fn directions_all(
        &self,
        pixels: &[Vector2<f64>],
    ) -> std::result::Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        if let Some(pin) = self.as_pinhole().filter(|p| p.is_valid()) {
            let (per_fx, per_fy) = (1.0 / pin.fx, 1.0 / pin.fy);
            let directions: Vec<Vector3<f64>> = pixels
                .iter()
                .map(|px| {
                    let y = (px.y - pin.cy) * per_fy;
                    Vector3::new((px.x - pin.cx - pin.skew * y) * per_fx, y, 1.0)
                })
                .collect();
            if directions
                .iter()
                .fold(true, |ok, d| ok & (d.x * d.x + d.y * d.y).is_finite())
            {
                return Ok(directions);
            }
        }
        self.unproject_all(pixels)
    }

    /// Whether a pixel lies on the image, `[-0.5, width - 0.5] x [-0.5, height - 0.5]` (true when the size is
    /// unknown and the pixel is finite).
    pub fn is_in_image(&self, pixel: &Vector2<f64>) -> bool {
        if !pixel.iter().all(|v| v.is_finite()) {
            return false;
        }
        match self.image_size {
            None => true,
            Some(s) => {
                (-0.5..=f64::from(s.width) - 0.5).contains(&pixel.x)
                    && (-0.5..=f64::from(s.height) - 0.5).contains(&pixel.y)
            }
        }
    }

    /// The model's name ([`ModelSpec::NAME`]): "pinhole", "opencv", "fisheye", "photogrammetric", ...
    pub fn model_name(&self) -> &'static str {
        self.model.info().name
    }

    /// The names of [`Camera::params`], in order ([`ModelSpec::PARAMS`]).
    pub fn param_names(&self) -> &'static [&'static str] {
        self.model.info().params
    }

    /// The model's parameters in the order of [`Camera::param_names`] (pixels in our convention).
    pub fn params(&self) -> Vec<f64> {
        self.model.params()
    }

    /// Checks that every parameter is finite, those the model declares positive ([`ModelSpec::POSITIVE`]: focal
    /// lengths, pixel sizes) are, and so is the image size.
    pub fn validate(&self) -> Result<()> {
        let info = self.model.info();
        let params = self.params();
        for (param, &value) in info.params.iter().zip(&params) {
            if !value.is_finite() {
                return Err(registry::not_finite(info.name, param, value));
            }
        }
        for &(param, kind) in info.positive {
            // a declared name is one of the parameters (the registry's tests check it); each is finite here
            let Some(at) = info.params.iter().position(|p| *p == param) else {
                continue;
            };
            let value = params[at];
            if value <= 0.0 {
                return Err(registry::not_positive(info.name, param, kind, value));
            }
        }
        if let Some(s) = self.image_size {
            if s.width == 0 || s.height == 0 {
                return Err(Error::InvalidInput(format!(
                    "camera image size is {} x {} px; width and height must be positive",
                    s.width, s.height
                )));
            }
        }
        Ok(())
    }
}

impl CameraModel for Camera {
    fn as_pinhole(&self) -> Option<Pinhole> {
        self.model.as_pinhole()
    }

    fn image_size(&self) -> Option<ImageSize> {
        self.image_size
    }

    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.model.project(point)
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        self.model.project_with_jacobian(point)
    }

    /// [`Camera::unproject_all`] of one pixel.
    fn unproject(&self, pixel: &Vector2<f64>) -> std::result::Result<Vector3<f64>, UnprojectError> {
        self.unproject_all(std::slice::from_ref(pixel))
            .map(|b| b[0])
            .map_err(|(_, e)| e)
    }
}
