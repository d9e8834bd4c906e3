"""Quaternion and frame arithmetic in numpy (w, x, y, z), shared by scene
building and retargeting. The core is Y up; Blender is Z up: a core point
(x, y, z) is the Blender point (x, -z, y), a +90 degree turn about X."""
import math

import numpy as np

# Y-up -> Z-up as a quaternion (w, x, y, z): +90 degrees about X.
Y_UP_TO_Z_UP = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0])


def qmul(a, b):
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def qconj(q):
    q = np.array(q, dtype=np.float64)
    q[..., 1:] *= -1.0
    return q


def qrot(q, v):
    """Rotates vectors v [..., 3] by unit quaternions q [..., 4]."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u = q[..., 1:]
    w = q[..., :1]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def qnormalize(q):
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def continuous_hemispheres(q):
    """Flips signs along axis 0 (time) so neighbouring keys interpolate the short way."""
    q = np.array(q, dtype=np.float64)
    for t in range(1, q.shape[0]):
        flip = np.sum(q[t] * q[t - 1], axis=-1) < 0.0
        q[t][flip] *= -1.0
    return q


def shortest_arc(a, b):
    """Unit quaternion turning unit vector a onto unit vector b; a half turn
    about the axis most perpendicular to a when they are opposite."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = float(np.dot(a, b))
    if d < -0.999999:
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 0.0, 1.0])
        axis /= np.linalg.norm(axis)
        return np.array([0.0, *axis])
    q = np.array([1.0 + d, *np.cross(a, b)])
    return q / np.linalg.norm(q)


def world_transforms(parents, translations, rotations):
    """World (position, rotation) of every bone from local ones: [..., B, 3], [..., B, 4]."""
    translations = np.asarray(translations, dtype=np.float64)
    rotations = np.asarray(rotations, dtype=np.float64)
    pos = np.zeros_like(translations)
    rot = np.zeros_like(rotations)
    for b, p in enumerate(parents):
        if p < 0:
            pos[..., b, :] = translations[..., b, :]
            rot[..., b, :] = rotations[..., b, :]
        else:
            pos[..., b, :] = pos[..., p, :] + qrot(rot[..., p, :], translations[..., b, :])
            rot[..., b, :] = qmul(rot[..., p, :], rotations[..., b, :])
    return pos, rot


def animation_arrays(anim):
    """Rest translations [B, 3], rest rotations [B, 4], root translations [T, 3], rotations [T, B, 4]."""
    return (np.asarray(anim["rest_translations"], dtype=np.float64),
            np.asarray(anim["rest_rotations"], dtype=np.float64),
            np.asarray(anim["root_translations"], dtype=np.float64),
            np.asarray(anim["rotations"], dtype=np.float64))


def animation_world_positions(anim):
    """World position of every bone origin at every frame (core frame, Y up): [T, B, 3]."""
    rest_t, _, root, rot = animation_arrays(anim)
    local_t = np.broadcast_to(rest_t, rot.shape[:2] + (3,)).copy()
    local_t[:, 0, :] = root
    pos, _ = world_transforms(anim["parents"], local_t, rot)
    return pos


def to_z_up(points):
    p = np.asarray(points, dtype=np.float64)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def pose_basis(anim, alignments):
    """Blender pose-bone basis (rotation_quaternion [T, B, 4], location [T, 3] of
    bone 0) for bones whose rest frames are the rig's rest frames turned by
    alignments [B, 4] (A): basis = A^-1 * Lrest^-1 * L(t) * A."""
    rest_t, rest_r, root, rot = animation_arrays(anim)
    align = np.asarray(alignments, dtype=np.float64)
    inv_rest = qconj(rest_r)
    local = qmul(inv_rest[None], rot)                       # qrest^-1 q(t)
    basis = qmul(qmul(qconj(align)[None], local), align[None])
    location = qrot(qconj(align[0]), qrot(inv_rest[0], root - rest_t[0]))
    return continuous_hemispheres(qnormalize(basis)), location


def pose_basis_on_rig(anim, blender_roots):
    """Pose-bone basis for an existing armature whose bone rest frames are the
    rig's rest frames (no alignment): bones without a Blender parent (listed in
    blender_roots) get their world motion relative to their world rest pose, so
    a synthetic root the armature does not have still moves them; the others
    get qrest^-1 * q(t). Returns rotations [T, B, 4] and locations [T, B, 3]."""
    rest_t, rest_r, root, rot = animation_arrays(anim)
    parents = anim["parents"]
    frames = rot.shape[0]
    local_t = np.broadcast_to(rest_t, (frames,) + rest_t.shape).copy()
    local_t[:, 0, :] = root
    pos, wrot = world_transforms(parents, local_t, rot)
    rest_pos, rest_wrot = world_transforms(parents, rest_t, rest_r)
    basis = qmul(qconj(rest_r)[None], rot)
    location = np.zeros((frames, len(parents), 3))
    for b in blender_roots:
        inv = qconj(rest_wrot[b])
        basis[:, b, :] = qmul(inv[None], wrot[:, b, :])
        location[:, b, :] = qrot(inv[None], pos[:, b, :] - rest_pos[b])
    return continuous_hemispheres(qnormalize(basis)), location
