"""Reference implementation of the published MXS2 longitudinal model, in numpy.

This is the one place where the model's curve maths lives in Python. The XML generator tabulates
it, and the tests use it as the oracle against which the JSBSim aircraft is judged. Every function
takes and returns arrays (broadcasting), SI units, angles in radians, body axes x forward and
z down, positive elevator trailing edge up (nose-up moment).

`ReferenceModel.effects` gives forces and moment; `integrate` flies it with a classical RK4 on
the longitudinal rigid-body equations, for comparisons with JSBSim.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .airframe import NOMINAL, Airframe
from .fits import Fits

ArrayLike = np.ndarray | float

# Longitudinal state layout used by `derivatives` and `integrate`.
STATE = ("x", "z", "u", "w", "theta", "q")
# Exponents (eta, tau, V_e) of the elevator cubic, in the fits file's monomial order.
CUBIC_POWERS = (
    (3, 0, 0), (2, 1, 0), (2, 0, 1), (1, 2, 0), (1, 1, 1), (1, 0, 2), (1, 2, 0), (0, 3, 0),
    (0, 2, 1), (0, 1, 2), (0, 0, 3), (2, 0, 0), (1, 1, 0), (0, 2, 0), (1, 0, 1), (0, 1, 1),
    (0, 0, 2), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 0),
)


def step_up(x: ArrayLike, p: float, k: float) -> np.ndarray:
    """H(x, p, k): a logistic step from 0 below p to 1 above it."""
    return 1.0 / (1.0 + np.exp(-2.0 * k * (np.asarray(x, dtype=float) - p)))


def window(x: ArrayLike, lo: float, hi: float, k: float) -> np.ndarray:
    """S(x, lo, hi, k): about 1 between lo and hi, about 0 outside."""
    return step_up(x, lo, k) * (1.0 - step_up(x, hi, k))


class ReferenceModel:
    """The MXS2 model of MODEL.md, parameterised by a fits file.

    `airframe` (jsbsim_mxs.aero.airframe) scales its terms and moves its mass, CG and pitch
    inertia as the JSBSim aircraft's uncertainty properties do; the default is the model itself.
    """

    def __init__(self, fits: Fits, airframe: Airframe = NOMINAL) -> None:
        self.fits = fits
        self.airframe = airframe
        g, m = fits.geometry, fits.mass
        self.mass = m.mass_kg * airframe.mass
        self.iyy = m.iyy_kgm2 * airframe.iyy
        self.rho = fits.environment.air_density_kgm3
        self.gravity = fits.environment.gravity_mps2
        self.s_w, self.c_w = g.wing_area_m2, g.wing_chord_m
        self.s_t, self.x_t = g.tail_area_m2, g.tail_arm_m
        # A CG moved aft puts the reference point further ahead of it.
        self.x_ref = g.ref_point_forward_of_cg_m + airframe.cg_x
        self.i_t = np.radians(g.tail_setting_deg)
        self.k = fits.smooth_step.default_sharpness

    # --- curves ------------------------------------------------------------------------------
    def cl_wing(self, alpha: ArrayLike) -> np.ndarray:
        f = self.fits.wing_lift
        a = np.asarray(alpha, dtype=float)
        ks, kd, kr = f.stall_sharpness, f.decay_sharpness, f.reversal_sharpness
        pd, nd, rev = np.radians([f.alpha_pos_decay_deg, f.alpha_neg_decay_deg, f.reversal_deg])
        ps, ns = f.alpha_pos_stall_rad, f.alpha_neg_stall_rad
        return (
            window(a, ns, ps, ks) * (f.cl0 + f.cla * a)
            + step_up(a, ps, ks) * (1 - step_up(a, pd, kd)) * (a + f.pos_post_stall_offset)
            + step_up(a, pd, kd) * f.flat_plate_slope * (np.pi / 2 - a) * (1 - step_up(a, rev, kr))
            + step_up(a, nd, kd) * (1 - step_up(a, ns, ks)) * (a + f.neg_post_stall_offset)
            + (1 - step_up(a, nd, kd)) * f.flat_plate_slope * (-np.pi / 2 - a)
            * step_up(a, -rev, kr)
        )

    def cd_wing(self, alpha: ArrayLike) -> np.ndarray:
        f = self.fits.wing_drag
        a = np.asarray(alpha, dtype=float)
        b = np.radians(f.blend_deg)
        s = window(a, -b, b, f.blend_sharpness)
        return s * (f.cda * (a - f.alpha0_rad) ** 2 + f.cd0) + (1 - s) * f.flat_plate_cd

    def cl_tail(self, a: ArrayLike) -> np.ndarray:
        f = self.fits.tail_lift
        a = np.asarray(a, dtype=float)
        k = self.k
        lin, end, rev = np.radians([f.linear_deg, f.plateau_end_deg, f.reversal_deg])
        off, slope = f.post_stall_offset, f.post_stall_slope
        return (
            f.slope * window(a, -lin, lin, k) * a
            + f.plateau * window(a, lin, end, k)
            + (np.pi / 2 - off - slope * a) * window(a, end, np.pi, k)
            * (1 - step_up(a, rev, f.reversal_sharpness))
            - f.plateau * window(a, -end, -lin, k)
            + (-np.pi / 2 + off - slope * a) * window(a, -np.pi, -end, k)
            * step_up(a, -rev, f.reversal_sharpness)
        )

    def cd_tail(self, a: ArrayLike) -> np.ndarray:
        f = self.fits.tail_drag
        a = np.asarray(a, dtype=float)
        inner, middle, outer = np.radians([f.inner_deg, f.middle_deg, f.outer_deg])
        s_in = window(a, -inner, inner, f.inner_sharpness)
        s_mid = window(a, -middle, middle, f.middle_sharpness)
        return (
            f.inner_gain * s_in * (f.inner_half * a) ** 2
            + s_mid * (1 - s_in) * f.middle_gain * (np.abs(a) - f.middle_offset)
            + f.flat_plate_cd * (1 - s_mid) * window(a, -outer, outer, f.outer_sharpness)
            + f.minimum_cd
        )

    def tail_normal(self, a: ArrayLike) -> np.ndarray:
        """CL_t cos a + CD_t sin a: the tail force coefficient that makes pitching moment."""
        a = np.asarray(a, dtype=float)
        return self.cl_tail(a) * np.cos(a) + self.cd_tail(a) * np.sin(a)

    def alpha_tail(self, alpha: ArrayLike) -> np.ndarray:
        downwash = 2.0 * self.cl_wing(alpha) / (np.pi * self.fits.geometry.downwash_aspect_ratio)
        return np.asarray(alpha, dtype=float) - downwash + self.i_t

    def cm_static(self, alpha: ArrayLike) -> np.ndarray:
        normal = self.tail_normal(self.alpha_tail(alpha))
        return self.x_t * self.s_t * normal / (self.s_w * self.c_w)

    def alpha_q(self, alpha: ArrayLike, q: ArrayLike, airspeed: ArrayLike) -> np.ndarray:
        """Tail angle seen with the pitch-rate induced velocity q x_t added."""
        a_t = self.alpha_tail(alpha)
        v = np.asarray(airspeed, dtype=float)
        return np.arctan2(v * np.sin(a_t) - np.asarray(q) * self.x_t, v * np.cos(a_t))

    def damping_moment(self, alpha: ArrayLike, q: ArrayLike, airspeed: ArrayLike) -> np.ndarray:
        """Delta M_q in N m (free-stream dynamic pressure)."""
        qbar = 0.5 * self.rho * np.asarray(airspeed, dtype=float) ** 2
        a_t = self.alpha_tail(alpha)
        a_q = self.alpha_q(alpha, q, airspeed)
        return self.x_t * qbar * self.s_t * (self.tail_normal(a_q) - self.tail_normal(a_t))

    def elevator_airspeed(self, airspeed: ArrayLike) -> np.ndarray:
        e = self.fits.elevator
        v = np.asarray(airspeed, dtype=float)
        if self.fits.elevator_airspeed_mode == "published":
            return np.full_like(v, e.published_airspeed_mps)
        return np.clip(v, e.clamp_min_mps, e.clamp_max_mps)

    def dcm_elevator(self, eta: ArrayLike, tau: ArrayLike, airspeed: ArrayLike) -> np.ndarray:
        x = np.asarray(eta, dtype=float)
        y = np.asarray(tau, dtype=float)
        z = self.elevator_airspeed(airspeed)
        total = np.zeros(np.broadcast(x, y, z).shape)
        for c, (i, j, n) in zip(self.fits.elevator.cubic, CUBIC_POWERS, strict=True):
            total = total + c * x**i * y**j * z**n
        return total

    def thrust(self, tau: ArrayLike, airspeed: ArrayLike) -> np.ndarray:
        t = np.asarray(tau, dtype=float)
        v = np.asarray(airspeed, dtype=float)
        c = self.fits.thrust.poly
        return c[0] * t**2 + c[1] * t * v + c[2] * v**2 + c[3] * t + c[4] * v + c[5]

    # --- forces ------------------------------------------------------------------------------
    def effects(self, u: ArrayLike, w: ArrayLike, q: ArrayLike, eta: ArrayLike,
                tau: ArrayLike) -> dict[str, np.ndarray]:
        """Body forces (N) and moment about the centre of mass (N m), with the terms behind them."""
        u, w, q = (np.asarray(v, dtype=float) for v in (u, w, q))
        alpha = np.arctan2(w, u)
        v = np.hypot(u, w)
        qbar = 0.5 * self.rho * v**2
        a = self.airframe
        cl, cd = self.cl_wing(alpha), self.cd_wing(alpha)
        lift, drag = qbar * self.s_w * cl * a.lift, qbar * self.s_w * cd * a.drag
        thrust = self.thrust(tau, v) * a.thrust
        cm = self.cm_static(alpha)
        dcm = self.dcm_elevator(eta, tau, v)
        m_q = self.damping_moment(alpha, q, v) * a.pitch_damping
        fx = thrust - drag * np.cos(alpha) + lift * np.sin(alpha)
        fz = -lift * np.cos(alpha) - drag * np.sin(alpha)
        m_ref = (qbar * self.s_w * self.c_w * (cm * a.pitching_moment + dcm * a.elevator)
                 + m_q)
        return {
            "alpha_rad": alpha, "airspeed_mps": v, "qbar_pa": qbar, "cl_wing": cl,
            "cd_wing": cd, "alpha_tail_rad": self.alpha_tail(alpha), "cm_static": cm,
            "alpha_q_rad": self.alpha_q(alpha, q, v), "m_damping_nm": m_q,
            "dcm_elevator": dcm, "thrust_n": thrust, "fx_body_n": fx, "fz_body_n": fz,
            # Z acts at the reference point, x_ref ahead of the centre of mass.
            "my_cg_nm": m_ref - self.x_ref * fz,
        }

    def derivatives(self, state: np.ndarray, eta: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """d/dt of (x, z, u, w, theta, q) in still air over a flat earth, z down; `state` may
        hold one state per column (6, n), with eta and tau of shape (n,)."""
        _, _, u, w, theta, q = state
        e = self.effects(u, w, q, eta, tau)
        st, ct = np.sin(theta), np.cos(theta)
        g = self.gravity
        return np.array([
            u * ct + w * st,
            -u * st + w * ct,
            e["fx_body_n"] / self.mass - q * w - g * st,
            e["fz_body_n"] / self.mass + q * u + g * ct,
            q,
            e["my_cg_nm"] / self.iyy,
        ])

    def integrate(self, state0: np.ndarray, controls: np.ndarray, *, dt: float = 0.01,
                  substeps: int = 100,
                  callback: Callable[[int, np.ndarray], None] | None = None) -> np.ndarray:
        """Fly `controls` (rows of elevator rad, throttle), each held for `dt`, with RK4.

        Forces are re-evaluated at every substep, so with enough substeps this is the exact
        solution of the continuous equations. Returns the state at the end of every step. Several
        flights at once: `state0` of shape (6, n) and `controls` of shape (steps, 2, n), for
        (steps, 6, n) (numpy's per-call cost, not the arithmetic, is most of a flight's time).
        """
        h = dt / substeps
        s = np.asarray(state0, dtype=float).copy()
        out = np.empty((len(controls), *s.shape))
        for i, (eta, tau) in enumerate(np.asarray(controls, dtype=float)):
            for _ in range(substeps):
                k1 = self.derivatives(s, eta, tau)
                k2 = self.derivatives(s + 0.5 * h * k1, eta, tau)
                k3 = self.derivatives(s + 0.5 * h * k2, eta, tau)
                k4 = self.derivatives(s + h * k3, eta, tau)
                s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            out[i] = s
            if callback is not None:
                callback(i, s)
        return out


def published_start(fits: Fits, airspeed: float = 15.0) -> np.ndarray:
    """The published episode start: level flight at a published trim point, at the origin."""
    t = fits.published_trim(airspeed)
    a = np.radians(t.alpha_deg)
    return np.array([0.0, 0.0, airspeed * np.cos(a), airspeed * np.sin(a), a, 0.0])
