"""The pose type: world -> camera, ``X_c = R X_w + t``, camera looking along +z, x right, y down.

Rotation forms: matrix, unit quaternion (w, x, y, z, Hamilton), rotation vector (OpenCV rvec), the crane paper's
alpha, beta, gamma (Wang & Zhao 2019, eq. 7 and 9: y-x-z on the photogrammetric rotation) and omega-phi-kappa
(Wolf & Dewitt: M = R_kappa R_phi R_omega, also on the photogrammetric rotation). The photogrammetric rotation of a
camera looking along -Z with y up is ``R_photo = diag(1, -1, -1) R``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _resect
from ._validate import as_array, input_error

if TYPE_CHECKING:
    from .camera import Camera


_F64 = NDArray[np.float64]


def _rotation(value: ArrayLike, name: str = "R") -> _F64:
    r = as_array(value, name, shape=(3, 3))
    err = np.abs(r.T @ r - np.eye(3)).max()
    if err > 1e-6 or np.linalg.det(r) < 0:
        raise input_error(f"{name} is not a rotation matrix (|R^T R - I| = {err:.2e}, det = {np.linalg.det(r):.3f})",
                          argument=name)
    return r


class Pose:
    """A camera pose world -> camera, with what the solver that found it reports.

    Attributes ``cost``, ``rms`` (px for pixel problems), ``residuals`` (per point; NaN for a point behind the
    camera), ``iterations``, ``converged``, ``ambiguous`` (another pose explains the data about as well),
    ``method``, ``inliers`` (bool mask, robust methods), ``stats`` (dict), ``covariance`` are ``None`` where the
    producer does not provide them.

    The verdict: ``fit_ok`` (the residuals are consistent with the stated noise, ``sigma_px`` or 1 px by default:
    every point in front of the camera, none beyond 10 sigma, the chi-square test at 0.1 %; for a RANSAC pose, a
    consensus larger than chance), ``warnings`` (a tuple of one-line reasons, empty when there is nothing to say)
    and ``trusted`` (converged, fit_ok and not ambiguous). A pose built by hand has nothing judged: ``fit_ok``
    True and no warnings.

    ``covariance`` is the first-order 6x6 covariance of ``(w, C)``: ``w`` the small rotation vector (rad) of the
    camera frame with ``R_true = exp([w]x) R`` (a left increment, the refinement's parametrization), then the camera
    centre ``C`` (input units). ``std_center``, ``std_angles_deg`` (alpha beta gamma) and ``std_opk_deg`` (omega
    phi kappa) derive from it; ``stats["sigma_source"]`` says whether its sigma was given or is the a-posteriori
    variance factor (widened by Student's t at small redundancy), with ``stats["redundancy"]``.
    """

    # The pose and its method in slots; what a solver reports in the instance's dict, the class's values (those of
    # a raw pose) standing where nothing was reported, so that the binding makes a raw pose (P3P's) with three
    # stores.
    __slots__ = ("R", "t", "method", "__dict__")

    R: _F64
    t: _F64
    method: str | None
    cost: float | None = None
    rms: float | None = None
    residuals: _F64 | None = None
    iterations: int = 0
    converged: bool = True
    ambiguous: bool = False
    fit_ok: bool = True
    warnings: tuple[str, ...] = ()
    inliers: NDArray[np.bool_] | None = None
    stats: dict[str, Any] | None = None
    covariance: _F64 | None = None
    #: The camera with the intrinsics estimated with the pose (``solve_pnp(..., unknown=...)``), else ``None``.
    camera: Camera | None = None
    #: The standard deviations of those intrinsics (``fx``, ``fy``, ``k``), else ``None``.
    intrinsics_std: dict[str, float] | None = None
    #: The world's scale estimated with the pose (``solve_gpnp(..., scale="unknown")``: the device sees
    #: ``scale * R X + t``), else ``None``.
    scale: float | None = None
    #: The standard deviation of that scale, else ``None``.
    scale_std: float | None = None
    #: Which lines are inliers (``ransac_pnp(..., lines=...)``), else ``None``.
    line_inliers: NDArray[np.bool_] | None = None

    def __init__(self, R: ArrayLike, t: ArrayLike, *, cost: float | None = None, rms: float | None = None,
                 residuals: ArrayLike | None = None, iterations: int = 0, converged: bool = True,
                 ambiguous: bool = False, method: str | None = None, inliers: ArrayLike | None = None,
                 stats: dict[str, Any] | None = None, covariance: ArrayLike | None = None) -> None:
        self.R = _rotation(R)
        self.t = as_array(t, "t", shape=(3,))
        self.cost = cost
        self.rms = rms
        self.residuals = None if residuals is None else np.asarray(residuals, dtype=np.float64)
        self.iterations = int(iterations)
        self.converged = bool(converged)
        self.ambiguous = bool(ambiguous)
        self.method = method
        self.inliers = None if inliers is None else np.asarray(inliers, dtype=bool)
        self.stats = stats
        self.covariance = None if covariance is None else np.asarray(covariance, dtype=np.float64)

    # --- constructors -------------------------------------------------------------------------------------------
    @classmethod
    def from_center(cls, R: ArrayLike, center: ArrayLike) -> Pose:
        """A pose from its rotation and camera centre (``t = -R C``)."""
        R = _rotation(R)
        return cls(R, -R @ as_array(center, "center", shape=(3,)))

    @classmethod
    def from_quaternion(cls, q: ArrayLike, t: ArrayLike) -> Pose:
        """A pose from a unit quaternion (w, x, y, z: scalar first, as COLMAP's ``images.txt`` and PoseLib's
        ``CameraPose.q``) and a translation. pycolmap's ``Rotation3d.quat`` (Eigen's coefficients) is (x, y, z, w),
        scalar last: use :meth:`from_pycolmap`, or reorder it as ``q[[3, 0, 1, 2]]``."""
        return cls(_resect.matrix_from_quaternion(as_array(q, "q", shape=(4,))), t)

    @classmethod
    def from_colmap(cls, qvec: ArrayLike, tvec: ArrayLike) -> Pose:
        """A pose from COLMAP's ``QW QX QY QZ`` and ``TX TY TZ`` (``images.txt``, ``images.bin``): world -> camera,
        the quaternion scalar first; the conversion :func:`resect.io.read_colmap` uses."""
        return cls.from_quaternion(as_array(qvec, "qvec", shape=(4,)), as_array(tvec, "tvec", shape=(3,)))

    @classmethod
    def from_pycolmap(cls, rigid3d: Any) -> Pose:
        """A pose from a pycolmap ``Rigid3d`` (``image.cam_from_world``, a method since pycolmap 3.12): read through
        its attributes ``rotation.quat`` (x, y, z, w, scalar last) and ``translation`` (3,); pycolmap itself is
        not imported."""
        try:
            xyzw, translation = rigid3d.rotation.quat, rigid3d.translation
        except AttributeError:
            hint = ""
            if callable(rigid3d):
                hint = (f"; {getattr(rigid3d, '__name__', 'it')} is a method: call it (image.cam_from_world(), a "
                        f"method since pycolmap 3.12)")
            elif hasattr(rigid3d, "cam_from_world"):
                hint = "; pass the image's pose, image.cam_from_world()"
            raise input_error(f"rigid3d must be a pycolmap.Rigid3d (with rotation.quat and translation), got "
                              f"{type(rigid3d).__name__}{hint}", argument="rigid3d") from None
        q = as_array(xyzw, "rigid3d.rotation.quat", shape=(4,))
        return cls.from_quaternion(q[[3, 0, 1, 2]], as_array(translation, "rigid3d.translation", shape=(3,)))

    @classmethod
    def from_poselib(cls, camera_pose: Any) -> Pose:
        """A pose from a PoseLib ``CameraPose`` (world -> camera, ``q`` as w, x, y, z, ``t``), read through those
        two attributes."""
        try:
            q, t = camera_pose.q, camera_pose.t
        except AttributeError:
            raise input_error(f"camera_pose must be a poselib.CameraPose (with q and t), got "
                              f"{type(camera_pose).__name__}", argument="camera_pose") from None
        return cls.from_quaternion(as_array(q, "camera_pose.q", shape=(4,)), as_array(t, "camera_pose.t", shape=(3,)))

    @classmethod
    def from_rvec(cls, rvec: ArrayLike, tvec: ArrayLike) -> Pose:
        """A pose from OpenCV's rvec and tvec, each (3,), (3, 1) (as ``cv2.solvePnP`` returns them) or (1, 3)."""
        return cls(_resect.matrix_from_rvec(as_array(rvec, "rvec", shape=(3,))), as_array(tvec, "tvec", shape=(3,)))

    @classmethod
    def from_photogrammetric(cls, R_photo: ArrayLike, center: ArrayLike) -> Pose:
        """A pose from the photogrammetric rotation (camera looking along -Z, y up) and the camera centre."""
        return cls.from_center(_resect.photo_from_cv(_rotation(R_photo, "R_photo")), center)

    @classmethod
    def from_euler_yxz_deg(cls, alpha: float, beta: float, gamma: float, center: ArrayLike) -> Pose:
        """A pose from the crane paper's alpha, beta, gamma (degrees, eq. 7) and the camera centre."""
        angles = np.radians(as_array([alpha, beta, gamma], "angles", shape=(3,)))
        return cls.from_photogrammetric(_resect.matrix_from_euler_yxz(angles), center)

    @classmethod
    def from_omega_phi_kappa_deg(cls, omega: float, phi: float, kappa: float, center: ArrayLike) -> Pose:
        """A pose from omega, phi, kappa (degrees) and the camera centre."""
        angles = np.radians(as_array([omega, phi, kappa], "angles", shape=(3,)))
        return cls.from_photogrammetric(_resect.matrix_from_omega_phi_kappa(angles), center)

    # --- views --------------------------------------------------------------------------------------------------
    @property
    def center(self) -> _F64:
        """Camera centre in world coordinates, ``C = -R^T t``."""
        return -self.R.T @ self.t

    @property
    def quaternion(self) -> _F64:
        """Unit quaternion (w, x, y, z), w >= 0."""
        return _resect.quaternion_from_matrix(self.R)

    @property
    def rvec(self) -> _F64:
        """Rotation vector (OpenCV rvec)."""
        return _resect.rvec_from_matrix(self.R)

    @property
    def R_photo(self) -> _F64:
        """The photogrammetric rotation ``diag(1, -1, -1) R`` (crane paper eq. 2-3)."""
        return _resect.photo_from_cv(self.R)

    @property
    def euler_yxz_deg(self) -> _F64:
        """The crane paper's alpha, beta, gamma in degrees (eq. 9 on the photogrammetric rotation)."""
        return np.degrees(_resect.euler_yxz_from_matrix(self.R_photo))

    @property
    def omega_phi_kappa_deg(self) -> _F64:
        """Omega, phi, kappa in degrees (on the photogrammetric rotation)."""
        return np.degrees(_resect.omega_phi_kappa_from_matrix(self.R_photo))

    @property
    def std_center(self) -> _F64 | None:
        """Standard deviations of the centre, from ``covariance``."""
        if self.covariance is None:
            return None
        return np.sqrt(np.diag(np.asarray(self.covariance))[3:])

    def _angle_std(self) -> tuple[_F64, _F64] | None:
        if self.covariance is None:
            return None
        cov_w = np.ascontiguousarray(np.asarray(self.covariance, dtype=np.float64)[:3, :3])
        abg, opk = _resect.angle_std_deg(np.ascontiguousarray(self.R), cov_w)
        return np.asarray(abg), np.asarray(opk)

    @property
    def std_angles_deg(self) -> _F64 | None:
        """Standard deviations (deg) of the crane paper's alpha, beta, gamma, through the Jacobian of the Euler
        conversion, from ``covariance``."""
        s = self._angle_std()
        return None if s is None else s[0]

    @property
    def std_opk_deg(self) -> _F64 | None:
        """Standard deviations (deg) of omega, phi, kappa, from ``covariance``."""
        s = self._angle_std()
        return None if s is None else s[1]

    def to_colmap(self) -> tuple[_F64, _F64]:
        """COLMAP's ``(qvec, tvec)`` of this pose: the quaternion (w, x, y, z; w >= 0) and the translation, world ->
        camera, as ``images.txt`` writes them (:meth:`from_colmap` reads them back)."""
        return self.quaternion, self.t.copy()

    def to_pycolmap(self) -> Any:
        """This pose as a ``pycolmap.Rigid3d`` (cam_from_world; imports pycolmap)."""
        import pycolmap  # an optional dependency, imported when asked for

        return pycolmap.Rigid3d(pycolmap.Rotation3d(self.quaternion[[1, 2, 3, 0]]), self.t.copy())

    def to_poselib(self) -> Any:
        """This pose as a ``poselib.CameraPose`` (imports poselib)."""
        import poselib  # an optional dependency, imported when asked for

        pose = poselib.CameraPose()
        pose.q, pose.t = self.quaternion, self.t.copy()
        return pose

    # --- algebra ------------------------------------------------------------------------------------------------
    def inverse(self) -> Pose:
        """The inverse transform camera -> world."""
        return Pose(self.R.T, -self.R.T @ self.t)

    def compose(self, other: Pose) -> Pose:
        """``self ∘ other``: first ``other``, then ``self``."""
        return Pose(self.R @ other.R, self.R @ other.t + self.t)

    def transform(self, points: ArrayLike) -> _F64:
        """World points (N, 3) into the camera frame."""
        return as_array(points, "points", columns=3) @ self.R.T + self.t

    @property
    def trusted(self) -> bool:
        """Whether the pose can be taken as it is: converged, a fit the noise explains, not ambiguous."""
        return self.converged and self.fit_ok and not self.ambiguous

    def to_dict(self) -> dict[str, Any]:
        """Every convention and every reported quantity as plain Python values (JSON-ready)."""
        d: dict[str, Any] = {
            "R": self.R.tolist(),
            "t": self.t.tolist(),
            "center": self.center.tolist(),
            "quaternion_wxyz": self.quaternion.tolist(),
            "rvec": self.rvec.tolist(),
            "euler_yxz_deg": self.euler_yxz_deg.tolist(),
            "omega_phi_kappa_deg": self.omega_phi_kappa_deg.tolist(),
            "method": self.method,
            "cost": self.cost,
            "rms": self.rms,
            "iterations": self.iterations,
            "converged": self.converged,
            "ambiguous": self.ambiguous,
            "fit_ok": self.fit_ok,
            "trusted": self.trusted,
            "warnings": list(self.warnings),
        }
        if d["rms"] is not None and not np.isfinite(d["rms"]):
            d["rms"] = None
        if self.residuals is not None:
            d["residuals"] = [None if np.isnan(r) else r for r in self.residuals.tolist()]
        if self.inliers is not None:
            d["inliers"] = self.inliers.tolist()
        if self.stats is not None:
            d["stats"] = self.stats
        if self.covariance is not None:
            d["covariance"] = np.asarray(self.covariance).tolist()
            d["std_center"] = np.asarray(self.std_center).tolist()
            d["std_angles_deg"] = np.asarray(self.std_angles_deg).tolist()
            d["std_opk_deg"] = np.asarray(self.std_opk_deg).tolist()
        return d

    def __repr__(self) -> str:
        c = ", ".join(f"{v:.6g}" for v in self.center)
        a = ", ".join(f"{v:.4f}" for v in self.euler_yxz_deg)
        extra = f", rms={self.rms:.4g}" if self.rms is not None else ""
        extra += "" if self.trusted else ", trusted=False"
        return f"Pose(center=[{c}], euler_yxz_deg=[{a}], method={self.method!r}{extra})"
