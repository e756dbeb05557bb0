"""Waterbot: hydrostatics (buoyancy of the submerged pipe segments), hydrodynamic damping, and thrust
allocation over four horizontal propellers to reach a 2-D waypoint while holding a heading.

MuJoCo has no volume-dependent buoyancy, so it is computed here: each pipe is cut into a few slices;
a slice whose axis is at depth d below the surface has the submerged circle-segment area A(r + d) and
gets the upward force rho g A L_slice at its axis point. The second pipe's slices skip the crossing
(|s| < r), where the first pipe already holds the volume. Everything goes into ``xfrc_applied``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from bmo3d.core.conventions import GRAVITY, wrap_angle
from bmo3d.core.jit import kernel
from bmo3d.sim._rot import wrap_angle_kernel, yaw_from_mat
from bmo3d.sim.state import RootState


@dataclass(frozen=True)
class WaterbotParams:
    """Constants of models/waterbot.xml, the water and the controller."""

    pipe_radius: float = 0.03  # m
    pipe_length: float = 0.6  # m
    slices: int = 6  # per pipe (the crossed pipe gets slices // 2 on each side of the crossing)
    rho: float = 1000.0  # kg/m^3, fresh water
    water_z: float = 0.0  # m, surface height
    prop_arm: float = 0.3  # m, propeller distance from the centre
    thrust_max: float = 1.5  # N per propeller, either direction
    damp_lin: tuple = (2.0, 2.0, 40.0)  # N/(m/s), surge, sway, heave (body)
    damp_quad: tuple = (8.0, 8.0, 30.0)  # N/(m/s)^2
    damp_rot_lin: tuple = (0.4, 0.4, 0.15)  # N m/(rad/s)
    damp_rot_quad: tuple = (0.1, 0.1, 0.05)  # N m/(rad/s)^2
    kp: float = 1.0  # 1/s^2, position loop
    kd: float = 1.0  # 1/s
    v_max: float = 0.5  # m/s, speed the position loop asks for at most
    yaw_wn: float = 2.0  # rad/s, heading hold
    yaw_zeta: float = 0.9
    # wind (bmo3d.sim.effects): drag 0.5 rho_air cd A |w - v| (w - v) on the part above water, an
    # assumed 0.02 m^2 (the frame's freeboard, the electronics box) at a bluff body's cd of 1
    air_area: float = 0.02  # m^2
    air_cd: float = 1.0

    def slice_points(self) -> tuple[np.ndarray, np.ndarray]:
        """((P, 3) slice centres in the body frame, (P,) slice lengths)."""
        half, r, k = 0.5 * self.pipe_length, self.pipe_radius, self.slices
        edges = np.linspace(-half, half, k + 1)
        sx, lx = 0.5 * (edges[1:] + edges[:-1]), np.diff(edges)
        side = np.linspace(r, half, k // 2 + 1)
        sy_pos = 0.5 * (side[1:] + side[:-1])
        sy, ly = np.concatenate([-sy_pos[::-1], sy_pos]), np.concatenate([np.diff(side)] * 2)
        pts = np.concatenate([np.stack([sx, 0 * sx, 0 * sx], 1), np.stack([0 * sy, sy, 0 * sy], 1)])
        return pts, np.concatenate([lx, ly])

    def allocation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions (4, 3), directions (4, 3) body frame, B (3, 4): thrusts -> [Fx, Fy, Mz])."""
        a = self.prop_arm
        pos = np.array([[a, 0, 0], [0, a, 0], [-a, 0, 0], [0, -a, 0]], dtype=float)
        dirs = np.array([[0, 1, 0], [-1, 0, 0], [0, -1, 0], [1, 0, 0]], dtype=float)
        moment = pos[:, 0] * dirs[:, 1] - pos[:, 1] * dirs[:, 0]
        return pos, dirs, np.stack([dirs[:, 0], dirs[:, 1], moment])


def segment_area(r: float, h: np.ndarray) -> np.ndarray:
    """Area of a circle of radius r submerged to height h (0 <= h <= 2r, clipped)."""
    h = np.clip(h, 0.0, 2.0 * r)
    c = r - h
    return r * r * np.arccos(np.clip(c / r, -1.0, 1.0)) - c * np.sqrt(np.maximum(2.0 * r * h - h * h, 0.0))


def waterline_z(p: WaterbotParams, mass: float) -> float:
    """Analytic floating height of the body origin (the pipes' axis plane) for a level waterbot."""
    _, lengths = p.slice_points()
    need = mass / p.rho  # m^3 of displaced water
    if need >= np.pi * p.pipe_radius**2 * lengths.sum():
        raise ValueError(f"a {mass} kg waterbot sinks: the pipes displace too little water")
    h, _ = brentq(
        lambda h: segment_area(p.pipe_radius, h) * lengths.sum() - need,
        0.0,
        2.0 * p.pipe_radius,
        xtol=1e-14,
        full_output=True,
    )
    return p.water_z + p.pipe_radius - float(h)


def _submerged(p: WaterbotParams, st: RootState, pts_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((N, P, 3) slice centres, world; (N, P) their submerged cross-sections)."""
    pts_w = st.pos_w[:, None, :] + np.einsum("nij,pj->npi", st.rot_wb, pts_b)
    return pts_w, segment_area(p.pipe_radius, p.pipe_radius + (p.water_z - pts_w[:, :, 2]))


def _wet(p: WaterbotParams, area: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(N, 1) how much of the damping acts: it fades in as the pipes submerge (full at half depth)."""
    wet = np.clip(area.sum(axis=1) / (np.pi * p.pipe_radius**2 * len(lengths)), 0.0, 1.0)[:, None] * 2.0
    return np.minimum(wet, 1.0)


def level_wet(p: WaterbotParams, mass: float) -> float:
    """The share of the damping that acts on a level waterbot floating at its waterline."""
    pts, lengths = p.slice_points()
    depth = p.pipe_radius + (p.water_z - waterline_z(p, mass))
    area = segment_area(p.pipe_radius, np.full((1, len(lengths)), depth))
    return float(_wet(p, area, lengths)[0, 0])


def hydro_wrench_w(
    p: WaterbotParams, st: RootState, com_w: np.ndarray, pts_b: np.ndarray, lengths: np.ndarray
) -> np.ndarray:
    """(N, 6) buoyancy + damping [force_w, torque_w] about each centre of mass."""
    rot = st.rot_wb
    pts_w, area = _submerged(p, st, pts_b)
    fz = p.rho * GRAVITY * area * lengths  # (N, P) upward
    arm = pts_w - com_w[:, None, :]
    out = np.zeros((len(rot), 6))
    out[:, 2] = fz.sum(axis=1)
    out[:, 3] = (arm[:, :, 1] * fz).sum(axis=1)  # r x (0, 0, fz)
    out[:, 4] = -(arm[:, :, 0] * fz).sum(axis=1)
    wet = _wet(p, area, lengths)
    v_b = np.matmul(st.vel_w[:, None, :], rot)[:, 0, :]
    w_b = st.omega_b
    f_b = -wet * (np.asarray(p.damp_lin) * v_b + np.asarray(p.damp_quad) * np.abs(v_b) * v_b)
    t_b = -wet * (np.asarray(p.damp_rot_lin) * w_b + np.asarray(p.damp_rot_quad) * np.abs(w_b) * w_b)
    out[:, :3] += np.matmul(rot, f_b[:, :, None])[:, :, 0]
    out[:, 3:] += np.matmul(rot, t_b[:, :, None])[:, :, 0]
    return out


def velocity_command(p: WaterbotParams, st: RootState, target_w) -> np.ndarray:
    """(N, 2) the position loop's velocity toward the 2-D waypoint, within ``v_max``."""
    v_des = p.kp / p.kd * (target_w[:, :2] - st.pos_w[:, :2])
    sp = np.linalg.norm(v_des, axis=1, keepdims=True)
    return v_des * np.minimum(1.0, p.v_max / np.maximum(sp, 1e-9))


def waypoint_wrench_b(p: WaterbotParams, mass: np.ndarray, izz: np.ndarray, st: RootState, v_des, yaw_d) -> np.ndarray:
    """(N, 3) desired [Fx, Fy, Mz] in the body frame: velocity ``v_des`` (N, 2), heading hold."""
    f_w = mass[:, None] * p.kd * (v_des - st.vel_w[:, :2])  # (N, 2)
    yaw = yaw_from_mat(st.rot_wb)
    c, s = np.cos(yaw), np.sin(yaw)
    mz = izz * (p.yaw_wn**2 * wrap_angle(yaw_d - yaw) - 2 * p.yaw_zeta * p.yaw_wn * st.omega_b[:, 2])
    return np.stack([c * f_w[:, 0] + s * f_w[:, 1], -s * f_w[:, 0] + c * f_w[:, 1], mz], axis=1)


def allocate(b_pinv: np.ndarray, wrench_b: np.ndarray, f_max: float) -> np.ndarray:
    """(N, 4) propeller thrusts for (N, 3) body wrenches, scaled down together to respect f_max."""
    f = wrench_b @ b_pinv.T
    scale = np.maximum(1.0, np.abs(f).max(axis=1, keepdims=True) / f_max)
    return f / scale


@kernel
def _segment_area1(r, h):  # pragma: no cover
    h = min(max(h, 0.0), 2.0 * r)
    c = r - h
    return r * r * np.arccos(min(max(c / r, -1.0), 1.0)) - c * np.sqrt(max(2.0 * r * h - h * h, 0.0))


@kernel
def control_kernel(
    xpos,
    xmat,
    xipos,
    qvel,
    xfrc,
    body,
    dof,
    targets_w,
    guard,
    v_safe_w,
    enabled,
    mass,
    izz,
    yaw_d,
    pts_b,
    lengths,
    prop_pos_b,
    prop_dir_b,
    b_pinv,
    prm,
    prop_thrust,
):  # pragma: no cover
    """One physics step for every waterbot, in place: :func:`hydro_wrench_w`, :func:`velocity_command`
    (``v_safe_w`` for robots in ``guard``), :func:`waypoint_wrench_b`, :func:`allocate`, the
    propeller wrench, written into ``xfrc`` rows ``body`` and ``prop_thrust``. ``prm`` = (r, water_z,
    rho g, kp / kd, v_max, kd, yaw_wn^2, 2 zeta wn, thrust_max, damp_lin (3), damp_quad (3),
    damp_rot_lin (3), damp_rot_quad (3))."""
    r_pipe, wz, rho_g, kpkd, v_max, kd, wn2, zw, f_max = (
        prm[0],
        prm[1],
        prm[2],
        prm[3],
        prm[4],
        prm[5],
        prm[6],
        prm[7],
        prm[8],
    )
    npts = pts_b.shape[0]
    full = np.pi * r_pipe**2 * npts
    f = np.empty(4)
    out = np.empty(6)
    for i in range(body.shape[0]):
        b = body[i]
        a = dof[i]
        rm = xmat[b]
        px, py, pz = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        cx, cy, cz = xipos[b, 0], xipos[b, 1], xipos[b, 2]
        # hydrostatics
        fzs = 0.0
        mx = 0.0
        my = 0.0
        asum = 0.0
        for k in range(npts):
            q0, q1, q2 = pts_b[k, 0], pts_b[k, 1], pts_b[k, 2]
            wx = px + ((rm[0] * q0 + rm[1] * q1) + rm[2] * q2)
            wy = py + ((rm[3] * q0 + rm[4] * q1) + rm[5] * q2)
            wzp = pz + ((rm[6] * q0 + rm[7] * q1) + rm[8] * q2)
            area = _segment_area1(r_pipe, r_pipe + (wz - wzp))
            fz = rho_g * area * lengths[k]
            fzs += fz
            mx += (wy - cy) * fz
            my += (wx - cx) * fz
            asum += area
        wet = min(max(asum / full, 0.0), 1.0) * 2.0
        wet = min(wet, 1.0)
        v0, v1, v2 = qvel[a], qvel[a + 1], qvel[a + 2]
        w0, w1, w2 = qvel[a + 3], qvel[a + 4], qvel[a + 5]
        vb0 = (v0 * rm[0] + v1 * rm[3]) + v2 * rm[6]
        vb1 = (v0 * rm[1] + v1 * rm[4]) + v2 * rm[7]
        vb2 = (v0 * rm[2] + v1 * rm[5]) + v2 * rm[8]
        fb0 = -wet * (prm[9] * vb0 + prm[12] * abs(vb0) * vb0)
        fb1 = -wet * (prm[10] * vb1 + prm[13] * abs(vb1) * vb1)
        fb2 = -wet * (prm[11] * vb2 + prm[14] * abs(vb2) * vb2)
        tb0 = -wet * (prm[15] * w0 + prm[18] * abs(w0) * w0)
        tb1 = -wet * (prm[16] * w1 + prm[19] * abs(w1) * w1)
        tb2 = -wet * (prm[17] * w2 + prm[20] * abs(w2) * w2)
        out[0] = 0.0 + ((rm[0] * fb0 + rm[1] * fb1) + rm[2] * fb2)
        out[1] = 0.0 + ((rm[3] * fb0 + rm[4] * fb1) + rm[5] * fb2)
        out[2] = fzs + ((rm[6] * fb0 + rm[7] * fb1) + rm[8] * fb2)
        out[3] = mx + ((rm[0] * tb0 + rm[1] * tb1) + rm[2] * tb2)
        out[4] = -my + ((rm[3] * tb0 + rm[4] * tb1) + rm[5] * tb2)
        out[5] = 0.0 + ((rm[6] * tb0 + rm[7] * tb1) + rm[8] * tb2)
        # waypoint controller
        if guard[i]:
            d0, d1 = v_safe_w[i, 0], v_safe_w[i, 1]
        else:
            d0 = kpkd * (targets_w[i, 0] - px)
            d1 = kpkd * (targets_w[i, 1] - py)
            sc = min(1.0, v_max / max(np.sqrt(d0 * d0 + d1 * d1), 1e-9))
            d0 *= sc
            d1 *= sc
        g0 = mass[i] * kd * (d0 - v0)
        g1 = mass[i] * kd * (d1 - v1)
        yaw = np.arctan2(rm[3], rm[0])
        c, s = np.cos(yaw), np.sin(yaw)
        mz = izz[i] * (wn2 * wrap_angle_kernel(yaw_d[i] - yaw) - zw * w2)
        u0, u1, u2 = c * g0 + s * g1, -s * g0 + c * g1, mz
        fmax_abs = 0.0
        for k in range(4):
            f[k] = (u0 * b_pinv[k, 0] + u1 * b_pinv[k, 1]) + u2 * b_pinv[k, 2]
            fmax_abs = max(fmax_abs, abs(f[k]))
        scale = max(1.0, fmax_abs / f_max)
        en = 1.0 if enabled[i] else 0.0
        sf0 = 0.0
        sf1 = 0.0
        sf2 = 0.0
        st0 = 0.0
        st1 = 0.0
        st2 = 0.0
        for k in range(4):
            fk = f[k] / scale * en
            prop_thrust[i, k] = fk
            e0, e1, e2 = fk * prop_dir_b[k, 0], fk * prop_dir_b[k, 1], fk * prop_dir_b[k, 2]
            fw0 = (rm[0] * e0 + rm[1] * e1) + rm[2] * e2
            fw1 = (rm[3] * e0 + rm[4] * e1) + rm[5] * e2
            fw2 = (rm[6] * e0 + rm[7] * e1) + rm[8] * e2
            q0, q1, q2 = prop_pos_b[k, 0], prop_pos_b[k, 1], prop_pos_b[k, 2]
            ax = px + ((rm[0] * q0 + rm[1] * q1) + rm[2] * q2) - cx
            ay = py + ((rm[3] * q0 + rm[4] * q1) + rm[5] * q2) - cy
            az = pz + ((rm[6] * q0 + rm[7] * q1) + rm[8] * q2) - cz
            sf0 += fw0
            sf1 += fw1
            sf2 += fw2
            st0 += ay * fw2 - az * fw1
            st1 += az * fw0 - ax * fw2
            st2 += ax * fw1 - ay * fw0
        xfrc[b, 0] = out[0] + sf0
        xfrc[b, 1] = out[1] + sf1
        xfrc[b, 2] = out[2] + sf2
        xfrc[b, 3] = out[3] + st0
        xfrc[b, 4] = out[4] + st1
        xfrc[b, 5] = out[5] + st2


class WaterbotDriver:
    """Hydrostatics, damping and the waypoint controller for N waterbots."""

    kind = "waterbot"
    params = WaterbotParams()
    use_kernel = True  # the compiled step; False runs the numpy reference (same maths)

    def __init__(self, scene, dt: float, params: WaterbotParams | None = None):
        self.p = params or WaterbotParams()
        self.scene = scene
        ids = scene.root_body_ids
        self.mass = scene.model.body_subtreemass[ids].copy()  # (N,)
        self.izz = scene.model.body_inertia[ids, 2].copy()
        self.pts_b, self.lengths = self.p.slice_points()
        self.prop_pos_b, self.prop_dir_b, b = self.p.allocation()
        self.b_pinv = np.linalg.pinv(b)
        self.yaw_d = np.zeros(scene.n)
        self.prop_thrust = np.zeros((scene.n, 4))  # (N, 4) N, for viewers and tests
        self._body = np.asarray(ids, dtype=np.int64)
        self._dof = np.asarray(scene.dof_adr, dtype=np.int64)
        self.f_ext: np.ndarray | None = None  # (N, 3) world forces of the aerodynamic effects
        p = self.p
        self._prm = np.array(
            [
                p.pipe_radius,
                p.water_z,
                p.rho * GRAVITY,
                p.kp / p.kd,
                p.v_max,
                p.kd,
                p.yaw_wn**2,
                2 * p.yaw_zeta * p.yaw_wn,
                p.thrust_max,
                *p.damp_lin,
                *p.damp_quad,
                *p.damp_rot_lin,
                *p.damp_rot_quad,
            ],
            dtype=float,
        )

    @staticmethod
    def frame_z(z: np.ndarray) -> np.ndarray:
        """Waterbots start level at their analytic waterline whatever z is asked."""
        import mujoco  # noqa: PLC0415

        from bmo3d.sim.scene import model_path  # noqa: PLC0415

        mass = float(mujoco.MjModel.from_xml_path(str(model_path("waterbot"))).body_subtreemass[1])
        return np.full(np.shape(z), waterline_z(WaterbotDriver.params, mass))

    def reset(self, st: RootState, yaw) -> None:
        self.yaw_d = np.asarray(yaw, dtype=float).copy()

    def on_targets(self, st: RootState, targets_w) -> None:
        pass

    def control_points(self, st: RootState) -> np.ndarray:
        """(N, 2) the points the safety layer keeps apart: the hulls' centres."""
        return st.pos_w[:, :2]

    def point_speed_limit(self) -> float:
        return self.p.v_max / np.sqrt(2.0)

    #: MuJoCo's broad phase is not filtered (:class:`~bmo3d.sim.separation.ContactFilter`): at mission
    #: densities every robot stayed live while moving (3 000 of them: 1.01 / 0.97 of the unfiltered
    #: time, Bflybots / waterbots) and the filter's upkeep cost ~10% at 100 (docs/scale.md). The bound
    #: below still bounds the shards' contact search (:mod:`bmo3d.sim.shards`).
    contact_filter = False

    def accel_bound(self) -> float:
        """m/s^2, twice a bound on a hull's acceleration without robot contacts: full thrust, the pipes
        wholly under water, gravity, and the effects' pushes up to a 30 m/s wind and a 2 m/s current
        (the damping only ever slows a hull): the contact filter's motion bound (and the shards')."""
        p, m = self.p, float(self.mass.min()) if len(self.mass) else 1.0
        volume = 2.0 * np.pi * p.pipe_radius**2 * p.pipe_length
        wind = 0.5 * 1.225 * p.air_cd * p.air_area * 30.0**2
        current = max(p.damp_lin[:2]) * 2.0 + max(p.damp_quad[:2]) * 2.0**2
        return 2.0 * ((4.0 * p.thrust_max + p.rho * GRAVITY * volume + wind + current) / m + GRAVITY)

    def nominal_velocity(self, data, st: RootState, targets_w) -> np.ndarray:
        """(N, 3) the velocity each waterbot would sail toward its waypoint (z = 0)."""
        v = np.zeros((len(targets_w), 3))
        v[:, :2] = velocity_command(self.p, st, targets_w)
        return v

    def control(self, data, st: RootState, targets_w, enabled, guard, v_safe_w, step: int) -> None:
        """One physics step; waterbots in ``guard`` sail the safety layer's ``v_safe_w``."""
        if self.use_kernel:
            self.prop_thrust = np.empty((len(self._body), 4))
            control_kernel(
                data.xpos,
                data.xmat,
                data.xipos,
                data.qvel,
                data.xfrc_applied,
                self._body,
                self._dof,
                np.asarray(targets_w, dtype=float),
                np.asarray(guard, dtype=bool),
                np.asarray(v_safe_w, dtype=float),
                np.asarray(enabled, dtype=bool),
                self.mass,
                self.izz,
                np.asarray(self.yaw_d, dtype=float),
                self.pts_b,
                self.lengths,
                self.prop_pos_b,
                self.prop_dir_b,
                self.b_pinv,
                self._prm,
                self.prop_thrust,
            )
            if self.f_ext is not None:
                data.xfrc_applied[self._body, :3] += self.f_ext
            return
        ids = self.scene.root_body_ids
        com_w = data.xipos[ids]
        wrench = hydro_wrench_w(self.p, st, com_w, self.pts_b, self.lengths)
        v_des = velocity_command(self.p, st, targets_w)
        v_des[guard] = v_safe_w[guard, :2]
        want_b = waypoint_wrench_b(self.p, self.mass, self.izz, st, v_des, self.yaw_d)
        f = allocate(self.b_pinv, want_b, self.p.thrust_max) * enabled[:, None]  # (N, 4)
        self.prop_thrust = f
        rot = st.rot_wb
        f_b = f[:, :, None] * self.prop_dir_b  # (N, 4, 3)
        f_w = np.einsum("nij,nkj->nki", rot, f_b)
        arm_w = st.pos_w[:, None, :] + np.einsum("nij,kj->nki", rot, self.prop_pos_b) - com_w[:, None, :]
        wrench[:, :3] += f_w.sum(axis=1)
        wrench[:, 3:] += np.cross(arm_w, f_w).sum(axis=1)
        if self.f_ext is not None:
            wrench[:, :3] += self.f_ext
        data.xfrc_applied[ids] = wrench

    def set_external_force(self, f_w: np.ndarray) -> None:
        """(N, 3) world-frame forces at the centres of mass, added at every step from now on."""
        self.f_ext = np.array(f_w, dtype=float)

    def wind_force_w(self, st: RootState, wind_w: np.ndarray) -> np.ndarray:
        """(N, 3) the air's drag on the hull above water, horizontal, on the airspeed."""
        rel = np.asarray(wind_w, dtype=float).copy()
        rel[:, :2] -= np.asarray(st.vel_w)[:, :2]
        rel[:, 2] = 0.0
        k = 0.5 * 1.225 * self.p.air_cd * self.p.air_area
        return k * np.linalg.norm(rel, axis=1, keepdims=True) * rel

    def current_force_w(self, st: RootState, current_w: np.ndarray) -> np.ndarray:
        """(N, 3) what a current ``current_w`` (3,) changes in the hull's surge and sway damping: the
        damping acts on the velocity through the water instead of over the ground."""
        rot = np.asarray(st.rot_wb)
        v_b = np.matmul(np.asarray(st.vel_w)[:, None, :], rot)[:, 0, :]
        c_b = np.matmul(np.broadcast_to(current_w, v_b.shape)[:, None, :], rot)[:, 0, :]
        lin, quad = np.asarray(self.p.damp_lin), np.asarray(self.p.damp_quad)

        def damping(u):
            return -(lin * u + quad * np.abs(u) * u)

        d_b = _wet(self.p, _submerged(self.p, st, self.pts_b)[1], self.lengths) * (damping(v_b - c_b) - damping(v_b))
        d_b[:, 2] = 0.0
        return np.matmul(rot, d_b[:, :, None])[:, :, 0]

    def arrived(self, st: RootState, targets_w, tol: float) -> np.ndarray:
        near = np.linalg.norm(st.pos_w[:, :2] - targets_w[:, :2], axis=1) < tol
        return near & (np.linalg.norm(st.vel_w[:, :2], axis=1) < 0.03)
