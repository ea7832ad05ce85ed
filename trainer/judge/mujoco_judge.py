#!/usr/bin/env python3
"""A second physics engine as judge: runs a policy file in MuJoCo on the robot's own URDF.

Everything the policy sees and does is the project's, re-implemented here from its definitions:
  - the robot: the TOML and the URDF beside it (joint order, postures, PD gains, per-joint torque and speed limits
    from the URDF's <limit> unless the TOML overrides them, armature, joint damping, success height);
  - the PD law: tau = clip(kp (q_des - q) - kd qd) inside the torque-speed envelope, explicit, every 1/400 s;
  - the observation (45 values: body-frame v and w, projected gravity, q, qd, the previous clipped action) with the
    evaluation's uniform sensor noise; the action mapping q_des = q + 0.1 clip(a, +-5), held for 4 physics steps;
  - the starts: random drops in a uniform orientation from 1.28-1.6 standing heights, uniform joint angles, starts
    with overlapping links or a link in the floor redrawn;
  - the success rule of `trainer eval`: after the first touchdown, the base above the success height for 0.5 s,
    starting within 5 s of the episode start.

Contact settings (docs/mujoco.md says why): elliptic friction cones (the tangential impulse capped to a disc, as in
the project's simulator), no noslip pass, impratio 1, the same friction coefficient on every geom (MuJoCo takes the
larger of a pair's), the Euler integrator at 400 Hz.

  python3 -m pip install mujoco numpy
  python3 trainer/judge/mujoco_judge.py --robot sim/robots/aidin8.toml --policy policies/ars.arspol --episodes 200

Prints one JSON object: success rate, time to recover, per-episode outcomes.
"""
import argparse
import hashlib
import json
import math
import os
import struct
import sys
import tomllib
import xml.etree.ElementTree as ET

try:
    import mujoco
    import numpy as np
except ImportError as e:
    print(f"mujoco_judge: {e}: python3 -m pip install mujoco==4.2.0 numpy==2.4.6", file=sys.stderr)
    sys.exit(2)

ACTION_SCALE = 0.1
ACTION_CLIP = 5.0
DECIMATION = 4
PHYSICS_HZ = 400.0
WINDOW_S = 5.0
HOLD_S = 0.5
DEFAULT_SUCCESS_FRACTION = 0.9
DROP_HEIGHT = (1.28, 1.6)
# Half-widths of the uniform sensor noise the evaluation adds (sim::ObsNoise::default).
NOISE = {"lin_vel": 0.1, "ang_vel": 0.2, "gravity": 0.0, "joint_pos": 0.01, "joint_vel": 1.5}


def fail(msg):
    print(f"mujoco_judge: {msg}", file=sys.stderr)
    sys.exit(2)


# ---------------------------------------------------------------- policy file (agent/POLICY_FORMAT.md)
def read_policy(path):
    try:
        data = open(path, "rb").read()
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    if len(data) < 16 or data[:8] != b"ARSPOLCY":
        fail(f"{path}: not a policy file")
    version, header_len = struct.unpack_from("<II", data, 8)
    if version != 1:
        fail(f"{path}: unsupported policy format version {version}")
    try:
        header = json.loads(data[16:16 + header_len].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        fail(f"{path}: unreadable header: {e}")
    blob_start = 16 + header_len
    blob_end = blob_start + header["blob_bytes"]
    if len(data) != blob_end + 32 or hashlib.sha256(data[:blob_end]).digest() != data[blob_end:]:
        fail(f"{path}: truncated or corrupt (length or checksum)")
    nets = []
    for net in header["networks"]:
        floats = np.frombuffer(data, "<f4", net["length"] // 4, blob_start + net["offset"]).astype(np.float64)
        w, pos, layers = net["widths"], 0, []
        norm = None
        if net["normaliser"] is not None:
            norm = (floats[:w[0]], floats[w[0]:2 * w[0]], net["normaliser"]["clip"])
            pos = 2 * w[0]
        for i in range(len(w) - 1):
            W = floats[pos:pos + w[i + 1] * w[i]].reshape(w[i + 1], w[i])
            pos += w[i + 1] * w[i]
            b = floats[pos:pos + w[i + 1]]
            pos += w[i + 1]
            layers.append((W, b))
        nets.append((net["role"], norm, layers))
    return header, nets


def mlp(net, x):
    _, norm, layers = net
    h = x
    if norm is not None:
        mean, std, clip = norm
        h = np.clip((h - mean) / std, -clip, clip)
    for i, (W, b) in enumerate(layers):
        h = W @ h + b
        if i + 1 < len(layers):
            h = np.where(h > 0, h, np.expm1(np.minimum(h, 0)))
    return h


def act(header, nets, obs):
    if header["kind"] == "single":
        return mlp(nets[0], obs)
    logits = mlp(nets[0], obs)
    return mlp(nets[1 + int(np.argmax(logits))], obs)


# ---------------------------------------------------------------- robot (sim/src/robot.rs, sim/src/pd.rs)
def per_joint(v, n=12):
    if v is None:
        return None
    if isinstance(v, (int, float)):
        return [float(v)] * n
    if len(v) == 3:
        return [float(v[j % 3]) for j in range(n)]
    if len(v) == n:
        return [float(x) for x in v]
    fail(f"expected one number, 3 or {n}, got {len(v)}")


def load_robot(toml_path):
    try:
        cfg = tomllib.load(open(toml_path, "rb"))
        urdf = os.path.join(os.path.dirname(toml_path), cfg["urdf"])
        root = ET.parse(urdf).getroot()
        for key in ("name", "joints", "actuators", "postures"):
            cfg[key]
        cfg["actuators"]["torque_speed_knee"]
        cfg["postures"]["standing"]
    except OSError as e:
        fail(f"{e.filename}: {e.strerror}")
    except (tomllib.TOMLDecodeError, ET.ParseError) as e:
        fail(f"{toml_path}: {e}")
    except KeyError as e:
        fail(f"{toml_path}: missing {e.args[0]!r}")
    limits = {}
    for j in root.findall("joint"):
        lim = j.find("limit")
        if lim is not None:
            limits[j.get("name")] = (float(lim.get("effort", 0)), float(lim.get("velocity", 0)))
    act_cfg = cfg["actuators"]
    names = cfg["joints"]
    for n in names:
        if n not in limits:
            fail(f"joint {n!r} has no <limit> in {urdf}")
    effort = per_joint(act_cfg.get("torque_limit")) or [limits[n][0] for n in names]
    velocity = per_joint(act_cfg.get("velocity_limit")) or [limits[n][1] for n in names]
    # Gains left out of the TOML, as sim::pd::default_kp: the legs' largest torque within the action's reach of
    # 0.1 * 5 rad, and kd = kp / 40.
    act_cfg.setdefault("kp", max(effort[j] for j in range(len(names)) if j % 3 != 0) / (0.1 * 5.0))
    act_cfg.setdefault("kd", act_cfg["kp"] / 40.0)
    return cfg, urdf, np.array(effort), np.array(velocity)


def build(cfg, urdf, friction, noslip, cone, impratio):
    spec = mujoco.MjSpec.from_file(urdf)
    spec.compiler.discardvisual = True
    body = spec.worldbody.first_body()
    body.add_freejoint()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50, 50, 0.1], name="floor")
    spec.option.timestep = 1.0 / PHYSICS_HZ
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.noslip_iterations = noslip
    spec.option.impratio = impratio
    m = spec.compile()
    m.geom_friction[:, 0] = friction
    a = cfg["actuators"]
    jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in cfg["joints"]]
    if min(jid) < 0:
        fail(f"a joint of the TOML is not in the compiled model: {cfg['joints']}")
    qadr = np.array([m.jnt_qposadr[j] for j in jid])
    dadr = np.array([m.jnt_dofadr[j] for j in jid])
    m.dof_armature[dadr] = a.get("armature", 0.0)
    m.dof_damping[dadr] = a.get("damping", 0.0)
    m.dof_frictionloss[dadr] = 0.0
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    limited = np.array([bool(m.jnt_limited[j]) for j in jid])
    rng = np.array([m.jnt_range[j] for j in jid])
    # A continuous joint works in one turn, as in the project's simulator.
    lower = np.where(limited, rng[:, 0], -math.pi)
    upper = np.where(limited, rng[:, 1], math.pi)
    # Starts draw each joint within one turn around the standing posture (sim::Robot::start_range).
    standing = np.array(cfg["postures"]["standing"], dtype=float)
    lower = np.maximum(lower, standing - math.pi)
    upper = np.minimum(upper, standing + math.pi)
    return m, qadr, dadr, floor, lower, upper


def base_height_upright(m, qadr, q, floor):
    """Base height above the floor when the lowest geom touches it, upright, joints at q (kinematic)."""
    d = mujoco.MjData(m)
    d.qpos[:3] = [0, 0, 10]
    d.qpos[3:7] = [1, 0, 0, 0]
    d.qpos[qadr] = q
    mujoco.mj_kinematics(m, d)
    lowest = min(
        d.geom_xpos[g][2] - (m.geom_rbound[g] if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE else 0.0)
        for g in range(m.ngeom) if g != floor and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE)
    return 10.0 - lowest


def uniform_quat(rng):
    while True:
        v = rng.standard_normal(4)
        n = np.linalg.norm(v)
        if n > 1e-3:
            return v / n


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", required=True, help="the robot's TOML (sim/robots/NAME.toml)")
    ap.add_argument("--policy", required=True)
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1_000_000)
    ap.add_argument("--friction", type=float, default=0.8)
    ap.add_argument("--noslip", type=int, default=0, help="MuJoCo noslip iterations")
    ap.add_argument("--cone", choices=["elliptic", "pyramidal"], default="elliptic", help="MuJoCo friction cone")
    ap.add_argument("--impratio", type=float, default=1.0, help="MuJoCo frictional-to-normal impedance ratio")
    ap.add_argument("--no-noise", action="store_true", help="evaluate without sensor noise")
    ap.add_argument("--actuators", choices=["ideal", "motor"], default=None,
                    help="where torques are clipped (sim::pd::ActuatorModel); default: the TOML's actuators.model, "
                         "else motor with a torque map, ideal without")
    a = ap.parse_args()
    if a.episodes < 1 or not (a.friction > 0) or a.noslip < 0 or not (a.impratio >= 1):
        fail("--episodes must be >= 1, --friction > 0, --noslip >= 0 and --impratio >= 1")

    cfg, urdf, tau_lim, vel_lim = load_robot(a.robot)
    header, nets = read_policy(a.policy)
    if header["robot"] != cfg["name"]:
        fail(f"the policy is for robot {header['robot']!r}, not {cfg['name']!r}")
    if header["obs_dim"] != 45 or header["act_dim"] != 12:
        fail("the policy's observation or action size is not the robot's (45, 12)")
    m, qadr, dadr, floor, lower, upper = build(cfg, urdf, a.friction, a.noslip, a.cone, a.impratio)
    act_cfg = cfg["actuators"]
    kp, kd, knee = act_cfg["kp"], act_cfg["kd"], act_cfg["torque_speed_knee"]
    standing = np.array(cfg["postures"]["standing"], dtype=float)
    h_stand = base_height_upright(m, qadr, standing, floor)

    # The height it stands at under PD, for the default success height.
    d = mujoco.MjData(m)

    torque_map = act_cfg.get("torque_map")
    model = a.actuators or act_cfg.get("model") or ("motor" if torque_map else "ideal")
    if model == "motor":
        if not torque_map:
            fail("--actuators motor needs an actuators.torque_map in the robot's TOML")
        T = np.array(torque_map, dtype=float)
        if abs(np.linalg.det(T)) < 1e-6 * np.abs(T).max() ** 3:
            fail("actuators.torque_map is singular: it cannot be the motor model's map")
        T_inv = np.linalg.inv(T)
        # Per motor (scap, hip, knee of each leg): the joint's limits, the hip motor's own peak.
        motor_lim = tau_lim.copy()
        motor_lim[1::3] = act_cfg.get("hip_torque_limit", tau_lim[1])

    def clip(raw, speed, peak, vmax):
        fast = (raw * speed > 0) & (np.abs(speed) > knee * vmax)
        avail = np.where(fast, peak * np.clip((vmax - np.abs(speed)) / (vmax - knee * vmax), 0, 1), peak)
        return np.clip(raw, -avail, avail)

    def pd(q_des):
        q, qd = d.qpos[qadr], d.qvel[dadr]
        raw = kp * (q_des - q) - kd * qd
        if model == "motor":
            # sim::pd::Actuators::leg_torques: clip in motor space (tau_m = T tau, omega_m = T^-T qd), map back.
            demand = (raw.reshape(4, 3) @ T.T).reshape(12)
            speed = (qd.reshape(4, 3) @ T_inv).reshape(12)
            tau = (clip(demand, speed, motor_lim, vel_lim).reshape(4, 3) @ T_inv.T).reshape(12)
        else:
            tau = clip(raw, qd, tau_lim, vel_lim)
        d.qfrc_applied[:] = 0
        d.qfrc_applied[dadr] = tau

    d.qpos[:3] = [0, 0, h_stand + 0.005]
    d.qpos[3:7] = [1, 0, 0, 0]
    d.qpos[qadr] = standing
    for _ in range(600):
        pd(standing)
        mujoco.mj_step(m, d)
    pd_height = float(d.qpos[2])
    success_h = cfg.get("task", {}).get("success_height", DEFAULT_SUCCESS_FRACTION * pd_height)

    steps = round((WINDOW_S + HOLD_S) * PHYSICS_HZ / DECIMATION)
    hold_steps = round(HOLD_S * PHYSICS_HZ / DECIMATION)
    dt = DECIMATION / PHYSICS_HZ
    episodes = []
    # Moments per joint of the clipped action's step-to-step change and of the joint acceleration over a policy
    # step (trainer eval's sigma_action_rate and sigma_joint_acceleration).
    moments = {k: [0, np.zeros(12), np.zeros(12)] for k in ("action_rate", "qdd")}

    def add(kind, x):
        m = moments[kind]
        m[0] += 1
        m[1] += x
        m[2] += x * x

    for ep in range(a.episodes):
        rng = np.random.default_rng(a.seed + ep)
        for _ in range(9):
            mujoco.mj_resetData(m, d)
            d.qpos[:3] = [0, 0, rng.uniform(*DROP_HEIGHT) * h_stand]
            d.qpos[3:7] = uniform_quat(rng)
            d.qpos[qadr] = rng.uniform(lower, upper)
            mujoco.mj_forward(m, d)
            if all(d.contact[i].dist >= 0 for i in range(d.ncon)):
                break
        prev = np.zeros(12)
        landed, above_since, recovered_at = False, None, None
        for k in range(steps):
            R = d.xmat[1].reshape(3, 3)
            obs = np.concatenate([R.T @ d.qvel[:3], d.qvel[3:6], R.T @ np.array([0, 0, -1.0]),
                                  d.qpos[qadr], d.qvel[dadr], prev])
            if not a.no_noise:
                half = np.concatenate([[NOISE["lin_vel"]] * 3, [NOISE["ang_vel"]] * 3, [NOISE["gravity"]] * 3,
                                       [NOISE["joint_pos"]] * 12, [NOISE["joint_vel"]] * 12, [0.0] * 12])
                obs = obs + rng.uniform(-half, half)
            out = act(header, nets, obs.astype(np.float32).astype(np.float64))
            a_t = np.where(np.isfinite(out), np.clip(out, -ACTION_CLIP, ACTION_CLIP), 0.0)
            q_des = d.qpos[qadr] + ACTION_SCALE * a_t
            qd_before = d.qvel[dadr].copy()
            for _ in range(DECIMATION):
                pd(q_des)
                mujoco.mj_step(m, d)
            if k > 0:
                add("action_rate", a_t - prev)
            add("qdd", (d.qvel[dadr] - qd_before) / dt)
            prev = a_t
            landed |= any(floor in (d.contact[i].geom1, d.contact[i].geom2) for i in range(d.ncon))
            if landed and d.qpos[2] > success_h:
                if above_since is None:
                    above_since = k
                if recovered_at is None and k + 1 - above_since >= hold_steps and above_since * dt <= WINDOW_S:
                    recovered_at = above_since * dt
            else:
                above_since = None
        episodes.append(recovered_at)
    times = sorted(t for t in episodes if t is not None)

    def sigma(n, total, sq):
        if n < 2:
            return 0.0
        mean = total / n
        return float(math.sqrt(max(sq / n - mean * mean, 0.0) * n / (n - 1)))

    def overall(kind):
        n, total, sq = moments[kind]
        return sigma(12 * n, total.sum(), sq.sum())

    def per_joint(kind):
        n, total, sq = moments[kind]
        return [sigma(n, total[j], sq[j]) for j in range(12)]

    print(json.dumps({
        "engine": "mujoco", "version": mujoco.__version__, "robot": cfg["name"], "policy": a.policy,
        "episodes": a.episodes, "seed": a.seed, "friction": a.friction, "cone": a.cone, "noslip": a.noslip, "impratio": a.impratio,
        "noise": not a.no_noise, "actuators": model, "success_height": round(float(success_h), 4),
        "standing_height_pd": round(pd_height, 4),
        "successes": len(times), "success_rate": len(times) / a.episodes,
        "time_to_recover_p50": times[len(times) // 2] if times else None,
        "sigma_action_rate": overall("action_rate"), "sigma_joint_acceleration": overall("qdd"),
        "sigma_action_rate_per_joint": per_joint("action_rate"),
        "sigma_joint_acceleration_per_joint": per_joint("qdd"),
        "recovered_at": episodes,
    }))


if __name__ == "__main__":
    main()
