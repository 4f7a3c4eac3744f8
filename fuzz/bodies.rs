//! The bodies of the fuzz targets, shared by `cargo fuzz` (fuzz/fuzz_targets/) and the smoke run of
//! `make test` (crates/resect-core/tests/fuzz_smoke.rs). Each decodes arbitrary bytes into the inputs of a public
//! entry point and checks the contract: no panic, no hang (every loop is capped), and either an error or a
//! finite answer.

use nalgebra::{Vector2, Vector3};
use resect_core::camera::{Camera, CameraModel, Rays, COLMAP_MODELS, MODELS};
use resect_core::estimate::{ransac_gpnp, ransac_pnp};
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::estimate::{solve_pnp_all, Method, SolveOptions};
use resect_core::pose::Pose;
use resect_core::robust::RansacOptions;

/// Reads numbers from fuzz bytes: raw f64 bit patterns (NaN, inf, subnormals, huge) or tame values in
/// [-32.768, 32.767], chosen by a mode byte, so that both the validation and the solvers' inner code are reached.
pub struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, at: 0 }
    }
    pub fn byte(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }
    fn raw(&mut self) -> f64 {
        let mut b = [0u8; 8];
        for x in b.iter_mut() {
            *x = self.byte();
        }
        f64::from_le_bytes(b)
    }
    fn tame(&mut self) -> f64 {
        let v = i16::from_le_bytes([self.byte(), self.byte()]);
        f64::from(v) / 1000.0
    }
    pub fn number(&mut self) -> f64 {
        match self.byte() % 8 {
            0 => self.raw(),
            1 => self.tame() * 1e6,
            _ => self.tame(),
        }
    }
    pub fn vector3(&mut self) -> Vector3<f64> {
        Vector3::new(self.number(), self.number(), self.number())
    }
    pub fn count(&mut self, max: usize) -> usize {
        usize::from(self.byte()) % (max + 1)
    }
}

fn finite_pose(p: &Pose) -> bool {
    p.rotation.iter().all(|x| x.is_finite()) && p.translation.iter().all(|x| x.is_finite())
}

/// A camera from the bytes: one of the registered models (`MODELS`, each as likely) with its example calibration,
/// each parameter kept, scaled, shifted or replaced by a decoded number; or a pinhole of decoded numbers. Most of
/// the replaced ones are refused by validation.
pub fn camera(r: &mut Reader) -> Option<Camera> {
    let which = usize::from(r.byte()) % (MODELS.len() + 1);
    let Some(model) = MODELS.get(which) else {
        return Camera::pinhole(r.number(), r.number(), r.number(), r.number(), r.number()).ok();
    };
    let params: Vec<f64> = model
        .example
        .iter()
        .map(|&v| match r.byte() % 16 {
            0..=9 => v,
            10..=12 => v * (1.0 + 0.01 * r.tame()),
            13 | 14 => v + 0.001 * r.tame(),
            _ => r.number(),
        })
        .collect();
    Camera::from_params(model.name, &params, None).ok()
}

/// Central PnP: every method of `Method::ALL` on decoded points and pixels.
pub fn pnp(data: &[u8]) {
    let mut r = Reader::new(data);
    let n = r.count(14);
    let method = Method::ALL[usize::from(r.byte()) % Method::ALL.len()];
    let Some(cam) = camera(&mut r) else { return };
    let points: Vec<Vector3<f64>> = (0..n).map(|_| r.vector3()).collect();
    let pixels: Vec<Vector2<f64>> = (0..n)
        .map(|_| Vector2::new(320.0 + 10.0 * r.number(), 240.0 + 10.0 * r.number()))
        .collect();
    let Ok(bearings) = pixels
        .iter()
        .map(|u| cam.unproject(u))
        .collect::<Result<Vec<_>, _>>()
    else {
        return;
    };
    assert!(bearings.iter().all(|b| b.iter().all(|x| x.is_finite())));
    if let Ok(found) = solve_pnp_all(
        &points,
        &bearings,
        method,
        &SolveOptions::default(),
        Some((&cam as &dyn CameraModel, &pixels)),
    ) {
        assert!(!found.is_empty());
        assert!(
            found.iter().all(|s| finite_pose(&s.pose)),
            "{method}: non-finite pose"
        );
    }
}

/// Generalized PnP: every method on decoded points and rays.
pub fn gpnp(data: &[u8]) {
    let mut r = Reader::new(data);
    let n = r.count(12);
    let method = GpnpMethod::ALL[usize::from(r.byte()) % GpnpMethod::ALL.len()];
    let points: Vec<Vector3<f64>> = (0..n).map(|_| r.vector3()).collect();
    let origins: Vec<Vector3<f64>> = (0..n).map(|_| r.vector3()).collect();
    let directions: Vec<Vector3<f64>> = (0..n).map(|_| r.vector3()).collect();
    let Ok(rays) = Rays::new(origins, directions) else {
        return;
    };
    let options = GpnpOptions::default();
    if let Ok(found) = solve_gpnp(&points, &rays, method, &options) {
        assert!(
            found.iter().all(|s| finite_pose(&s.pose)),
            "{method}: non-finite pose"
        );
    }
}

/// RANSAC, central and generalized, with decoded options.
pub fn ransac(data: &[u8]) {
    let mut r = Reader::new(data);
    let n = r.count(30);
    let options = RansacOptions {
        threshold: r.number(),
        confidence: r.number(),
        max_iterations: usize::from(r.byte()) * 4,
        min_iterations: usize::from(r.byte() % 32),
        seed: u64::from(r.byte()),
        ..RansacOptions::default()
    };
    let points: Vec<Vector3<f64>> = (0..n).map(|_| r.vector3()).collect();
    let directions: Vec<Vector3<f64>> = (0..n).map(|_| r.vector3()).collect();
    if r.byte().is_multiple_of(2) {
        if let Ok(found) = ransac_pnp(&points, &directions, None, &options) {
            assert!(finite_pose(&found.pose));
        }
    } else {
        let origins: Vec<Vector3<f64>> = (0..n).map(|_| r.vector3()).collect();
        let Ok(rays) = Rays::new(origins, directions) else {
            return;
        };
        if let Ok(found) = ransac_gpnp(&points, &rays, &options) {
            assert!(finite_pose(&found.pose));
        }
    }
}

/// Camera models: construction from arbitrary COLMAP parameters or from a registered model's, then projection and
/// unprojection, and the round trips through the model's own parameters and COLMAP's.
pub fn camera_models(data: &[u8]) {
    let mut r = Reader::new(data);
    let which = usize::from(r.byte()) % (COLMAP_MODELS.len() + 1);
    let (name, cam) = match COLMAP_MODELS.get(which) {
        Some(&(name, _)) => {
            let count = r.count(16);
            let params: Vec<f64> = (0..count).map(|_| r.number()).collect();
            (name, Camera::colmap(name, &params, 640, 480))
        }
        None => match camera(&mut r) {
            Some(cam) => (cam.model_name(), Ok(cam)),
            None => return,
        },
    };
    let Ok(cam) = cam else {
        return;
    };
    let again = Camera::from_params(cam.model_name(), &cam.params(), cam.image_size());
    assert_eq!(
        again.ok(),
        Some(cam),
        "{name}: not rebuilt from its parameters"
    );
    if let Some((colmap, params)) = cam.to_colmap() {
        let size = cam.image_size().unwrap_or(resect_core::camera::ImageSize {
            width: 640,
            height: 480,
        });
        let back = Camera::colmap(colmap, &params, size.width, size.height)
            .unwrap_or_else(|e| panic!("{name}: not rebuilt from {colmap}: {e}"));
        assert_eq!(back.model_name(), cam.model_name(), "{name} -> {colmap}");
        for (a, b) in back.params().iter().zip(cam.params()) {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "{name} -> {colmap}: {a} vs {b}"
            );
        }
    }
    for _ in 0..4 {
        let pixel = Vector2::new(r.number(), r.number());
        if let Ok(bearing) = cam.unproject(&pixel) {
            assert!(
                bearing.iter().all(|x| x.is_finite()),
                "{name}: non-finite bearing"
            );
            assert!(
                (bearing.norm() - 1.0).abs() < 1e-9,
                "{name}: bearing not unit"
            );
        }
        let _ = cam.project(&r.vector3());
    }
}
