"""Compiled checks of a :class:`planning.spheres.model.SphereScene`: forward kinematics of the
sphere centres, spheres against the scene's primitives and against each other, for one
configuration, a batch, or an edge at its check step.

Compiled with numba (``cache=True``: the machine code is written beside this module's source in
``__pycache__`` on first use, a few seconds, and read back afterwards). Every function takes the
scene's :attr:`~planning.spheres.model.SphereScene.arrays` tuple (``S``) and a
:func:`workspace` of scratch arrays, so a check allocates nothing. A configuration is free when
no sphere of a shape comes within the margin (m) of an obstacle the shape is tested against and
no two spheres of a tested shape pair come within the self margin (m) of each other. Each shape's spheres sit under a tree of bounding
balls (:func:`planning.spheres.covering.sphere_tree`), descended only where a ball reaches
something, and a node's centre is carried into W only when it is tested. Units: m, rad.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Positions in SphereScene.arrays.
_PARENT, _KIND, _X_PF, _X_MC, _X_FM0, _AXIS, _QI = 0, 1, 2, 3, 4, 5, 6
_GEOM_BODY, _NSTART, _NC, _NR, _NCHILD, _PAIRS = 7, 8, 9, 10, 11, 12
_OBS_KIND, _OBS_POSE, _OBS_SIZE, _OBS_BALL, _ALLOWED, _MARGIN, _SELF_MARGIN = 13, 14, 15, 16, 17, 18, 19


def workspace(S: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scratch arrays for the kernels: body poses (nb + 3, 4, 4: the bodies', then three for
    the kinematics' products), the node stack of a tree's descent against an obstacle (nn,) and
    the node-pair stack of two trees' descent against each other (2 nn + 2, 2)."""
    nn = len(S[_NR])
    return np.zeros((len(S[_PARENT]) + 3, 4, 4)), np.zeros(nn + 1, dtype=np.int64), np.zeros((2 * nn + 2, 2), dtype=np.int64)


@njit(cache=True)
def body_poses(q, S, poses):
    """The robot's body poses in W at ``q`` (rad) into ``poses`` (a :func:`workspace`'s): per body
    X_WC = X_WP X_PF X_FM(q) X_MC, with X_FM a weld's fixed one, a rotation about the joint's
    axis (Rodrigues) or a translation along it."""
    parent, kind, X_PF, X_MC, X_FM0, axis, qi = S[_PARENT], S[_KIND], S[_X_PF], S[_X_MC], S[_X_FM0], S[_AXIS], S[_QI]
    m, a, c = poses[-3], poses[-2], poses[-1]  # scratch rows of the workspace, past the bodies
    for b in range(len(parent)):
        k = kind[b]
        if k == 0:
            for i in range(3):
                for j in range(4):
                    m[i, j] = X_FM0[b, i, j]
        else:
            for i in range(3):
                for j in range(4):
                    m[i, j] = 1.0 if i == j else 0.0
            theta = q[qi[b]]
            x, y, z = axis[b, 0], axis[b, 1], axis[b, 2]
            if k == 2:
                m[0, 3], m[1, 3], m[2, 3] = x * theta, y * theta, z * theta
            else:
                co, si = np.cos(theta), np.sin(theta)
                v = 1.0 - co
                m[0, 0], m[0, 1], m[0, 2] = co + x * x * v, x * y * v - z * si, x * z * v + y * si
                m[1, 0], m[1, 1], m[1, 2] = y * x * v + z * si, co + y * y * v, y * z * v - x * si
                m[2, 0], m[2, 1], m[2, 2] = z * x * v - y * si, z * y * v + x * si, co + z * z * v
        # a = X_PF m
        for i in range(3):
            for j in range(4):
                a[i, j] = X_PF[b, i, 0] * m[0, j] + X_PF[b, i, 1] * m[1, j] + X_PF[b, i, 2] * m[2, j]
            a[i, 3] += X_PF[b, i, 3]
        # c = a X_MC
        for i in range(3):
            for j in range(4):
                c[i, j] = a[i, 0] * X_MC[b, 0, j] + a[i, 1] * X_MC[b, 1, j] + a[i, 2] * X_MC[b, 2, j]
            c[i, 3] += a[i, 3]
        p = parent[b]
        for i in range(3):
            for j in range(4):
                if p < 0:
                    poses[b, i, j] = c[i, j]
                else:
                    poses[b, i, j] = poses[p, i, 0] * c[0, j] + poses[p, i, 1] * c[1, j] + poses[p, i, 2] * c[2, j]
            if p >= 0:
                poses[b, i, 3] += poses[p, i, 3]
        poses[b, 3, 0] = poses[b, 3, 1] = poses[b, 3, 2] = 0.0
        poses[b, 3, 3] = 1.0


@njit(cache=True)
def _within(px, py, pz, kind, pose, size, o, reach):
    """Whether point (px, py, pz) (W) is within ``reach`` (m) of obstacle ``o`` (scalars and
    whole arrays in: no array views made in the inner loops; squared distances where the shape
    allows)."""
    dx, dy, dz = px - pose[o, 0, 3], py - pose[o, 1, 3], pz - pose[o, 2, 3]
    x = pose[o, 0, 0] * dx + pose[o, 1, 0] * dy + pose[o, 2, 0] * dz
    y = pose[o, 0, 1] * dx + pose[o, 1, 1] * dy + pose[o, 2, 1] * dz
    z = pose[o, 0, 2] * dx + pose[o, 1, 2] * dy + pose[o, 2, 2] * dz
    k = kind[o]
    if k == 0:  # box: half extents
        ex = max(abs(x) - size[o, 0], 0.0)
        ey = max(abs(y) - size[o, 1], 0.0)
        ez = max(abs(z) - size[o, 2], 0.0)
        return ex * ex + ey * ey + ez * ez <= reach * reach
    if k == 1:  # cylinder: radius, half length along z
        rho2 = x * x + y * y
        ez = max(abs(z) - size[o, 1], 0.0)
        if rho2 <= size[o, 0] * size[o, 0]:
            return ez <= reach
        er = np.sqrt(rho2) - size[o, 0]
        return er * er + ez * ez <= reach * reach
    if k == 2:  # sphere
        r = reach + size[o, 0]
        return x * x + y * y + z * z <= r * r
    if k == 3:  # capsule: radius, half length of the segment along z
        zc = min(max(z, -size[o, 1]), size[o, 1])
        r = reach + size[o, 0]
        return x * x + y * y + (z - zc) * (z - zc) <= r * r
    return z <= reach  # half space z <= 0


@njit(cache=True)
def _in_world(poses, b, c, n):
    """Node ``n``'s centre ``c[n]`` (in body ``b``'s frame) in W."""
    return (
        poses[b, 0, 0] * c[n, 0] + poses[b, 0, 1] * c[n, 1] + poses[b, 0, 2] * c[n, 2] + poses[b, 0, 3],
        poses[b, 1, 0] * c[n, 0] + poses[b, 1, 1] * c[n, 1] + poses[b, 1, 2] * c[n, 2] + poses[b, 1, 3],
        poses[b, 2, 0] * c[n, 0] + poses[b, 2, 1] * c[n, 1] + poses[b, 2, 2] * c[n, 2] + poses[b, 2, 3],
    )


@njit(cache=True)
def state_free(q, S, poses, stack, pair_stack):
    """Whether configuration ``q`` (rad) is free in the scene (see the module docstring): each
    shape's ball tree is descended where a node's ball reaches an obstacle (or the other shape's
    node), and a leaf (a sphere) that reaches one is a collision."""
    body_poses(q, S, poses)
    geom_body, nstart, nc, nr, nchild, pairs = S[_GEOM_BODY], S[_NSTART], S[_NC], S[_NR], S[_NCHILD], S[_PAIRS]
    kind, pose, size, ball, allowed, margin = S[_OBS_KIND], S[_OBS_POSE], S[_OBS_SIZE], S[_OBS_BALL], S[_ALLOWED], S[_MARGIN]
    self_margin = S[_SELF_MARGIN]
    for g in range(len(geom_body)):
        root = nstart[g]
        if root == nstart[g + 1]:
            continue
        b = geom_body[g]
        rx, ry, rz = _in_world(poses, b, nc, root)
        for o in range(len(kind)):
            if not allowed[g, o]:
                continue
            # The obstacle's own ball first (a few operations), then its shape.
            dx, dy, dz, reach = rx - ball[o, 0], ry - ball[o, 1], rz - ball[o, 2], nr[root] + margin + ball[o, 3]
            if dx * dx + dy * dy + dz * dz > reach * reach:
                continue
            if not _within(rx, ry, rz, kind, pose, size, o, nr[root] + margin):
                continue
            if nchild[root, 0] < 0:
                return False
            stack[0], stack[1] = root + nchild[root, 0], root + nchild[root, 1]
            top = 2
            while top > 0:
                top -= 1
                n = stack[top]
                x, y, z = _in_world(poses, b, nc, n)
                if not _within(x, y, z, kind, pose, size, o, nr[n] + margin):
                    continue
                if nchild[n, 0] < 0:
                    return False
                stack[top], stack[top + 1] = root + nchild[n, 0], root + nchild[n, 1]
                top += 2
    for k in range(len(pairs)):
        g, h = pairs[k, 0], pairs[k, 1]
        bg, bh, rg, rh = geom_body[g], geom_body[h], nstart[g], nstart[h]
        if rg == nstart[g + 1] or rh == nstart[h + 1]:
            continue
        pair_stack[0, 0], pair_stack[0, 1] = rg, rh
        top = 1
        while top > 0:
            top -= 1
            i, j = pair_stack[top, 0], pair_stack[top, 1]
            xi, yi, zi = _in_world(poses, bg, nc, i)
            xj, yj, zj = _in_world(poses, bh, nc, j)
            dx, dy, dz = xi - xj, yi - yj, zi - zj
            if dx * dx + dy * dy + dz * dz > (nr[i] + nr[j] + self_margin) ** 2:
                continue
            leaf_i, leaf_j = nchild[i, 0] < 0, nchild[j, 0] < 0
            if leaf_i and leaf_j:
                return False
            if leaf_j or (not leaf_i and nr[i] >= nr[j]):  # descend the larger ball
                pair_stack[top, 0], pair_stack[top, 1] = rg + nchild[i, 0], j
                pair_stack[top + 1, 0], pair_stack[top + 1, 1] = rg + nchild[i, 1], j
            else:
                pair_stack[top, 0], pair_stack[top, 1] = i, rh + nchild[j, 0]
                pair_stack[top + 1, 0], pair_stack[top + 1, 1] = i, rh + nchild[j, 1]
            top += 2
    return True


@njit(cache=True)
def states_free(qs, S, poses, stack, pair_stack):
    """:func:`state_free` for each row of ``qs`` (k, n): a bool array."""
    out = np.empty(len(qs), dtype=np.bool_)
    for i in range(len(qs)):
        out[i] = state_free(qs[i], S, poses, stack, pair_stack)
    return out


@njit(cache=True)
def edge_states_free(q1, q2, step, S, poses, stack, pair_stack):
    """The states of the edge ``q1`` -> ``q2`` at ``step`` (rad) apart, ``q1`` excluded (k, n),
    and whether each is free in the scene: one call for a whole edge (a call from Python costs
    tens of microseconds, a check a few)."""
    d = q2 - q1
    n = max(1, int(np.ceil(np.sqrt(np.sum(d * d)) / step)))
    qs = np.empty((n, q1.shape[0]))
    free = np.empty(n, dtype=np.bool_)
    for i in range(n):
        qs[i] = q1 + d * ((i + 1) / n)
        free[i] = state_free(qs[i], S, poses, stack, pair_stack)
    return qs, free


#: The edge check's rake: the states ``RAKE`` apart first, then the ones between (a collision
#: is found after fewer checks than walking from one end).
RAKE = 8


@njit(cache=True)
def edge_free(q1, q2, step, limit, S, poses, stack, pair_stack):
    """Whether the straight edge ``q1`` -> ``q2`` is free at states ``step`` (rad, L2) apart:
    ``q2`` first, then the states between in :data:`RAKE` passes (every RAKE-th, then the next
    offsets; ``q1`` itself is not checked: an edge grows from a state known free), checking at
    most ``limit`` states (an edge that needs more is not free: a check budget ends inside it).
    Returns (free, states checked)."""
    d = q2 - q1
    length = np.sqrt(np.sum(d * d))
    n = max(1, int(np.ceil(length / step)))
    if limit < 1:
        return False, 0
    if not state_free(q2, S, poses, stack, pair_stack):
        return False, 1
    checked = 1
    q = np.empty_like(q1)
    for offset in range(RAKE):
        for i in range(1 + offset, n, RAKE):
            if checked >= limit:
                return False, checked
            f = i / n
            for j in range(q.shape[0]):
                q[j] = q1[j] + d[j] * f
            checked += 1
            if not state_free(q, S, poses, stack, pair_stack):
                return False, checked
    return True, checked


# ------------------------------------------------------------------ RRT-Connect
#
# The search loop lives here, beside the checks it calls: numba's cache is invalidated only when
# the source file of the cached function changes, so a compiled caller in another module would
# keep running an old copy of an edited check.

_TRAPPED, _ADVANCED, _REACHED = 0, 1, 2


@njit(cache=True)
def _nearest(nodes, size, q):
    best, best_d = 0, np.inf
    for i in range(size):
        d = 0.0
        for j in range(q.shape[0]):
            e = nodes[i, j] - q[j]
            d += e * e
        if d < best_d:
            best, best_d = i, d
    return best


@njit(cache=True)
def _extend(nodes, parent, sizes, t, target, extend, step, limit, S, poses, stack, pair_stack):
    """Grow tree ``t`` from its nearest node towards ``target`` by at most ``extend`` (rad),
    checking at most ``limit`` states. Returns (status, new node, checks)."""
    near = _nearest(nodes[t], sizes[t], target)
    q_near = nodes[t, near]
    d = target - q_near
    length = np.sqrt(np.sum(d * d))
    reached = length <= extend
    q_new = target.copy() if reached else q_near + d * (extend / length)
    free, checks = edge_free(q_near, q_new, step, limit, S, poses, stack, pair_stack)
    if not free or sizes[t] >= nodes.shape[1]:
        return _TRAPPED, -1, checks
    i = sizes[t]
    nodes[t, i] = q_new
    parent[t, i] = near
    sizes[t] += 1
    return (_REACHED if reached else _ADVANCED), i, checks


@njit(cache=True)
def _joined(nodes, parent, a, ia, ib):
    """The path from tree 0's root to tree 1's through tree ``a``'s node ``ia`` and the other
    tree's node ``ib`` (-1: its root's side is empty), which the connection joined."""
    b = 1 - a
    rows = []
    i = ia
    while i >= 0:
        rows.append((a, i))
        i = parent[a, i]
    rows.reverse()
    i = ib
    while i >= 0:
        rows.append((b, i))
        i = parent[b, i]
    k = len(rows)
    path = np.empty((k, nodes.shape[2]))
    for r in range(k):
        t, i = rows[r] if a == 0 else rows[k - 1 - r]
        path[r] = nodes[t, i]
    return path


@njit(cache=True)
def rrt_connect(start, goal, lower, upper, extend, step, max_checks, seed, S, poses, stack, pair_stack):
    """RRT-Connect from ``start`` to ``goal`` (rad) in the sphere scene ``S``.

    ``start`` and ``goal`` are (k, n) arrays: each tree's root (row 0, free in the scene) and its
    seeds (rows 1..k-1: states joined to the root by edges known free, e.g. a grasp's retreat
    moves), the seeds hung from the root. Returns (path (k, n) from the start's root to the
    goal's, or an empty (0, n) array; checks). Seeds numba's generator with ``seed``; stops
    after ``max_checks`` state checks."""
    np.random.seed(seed)
    n = start.shape[1]
    cap = min(max_checks + 2, 1024) + len(start) + len(goal)
    nodes = np.empty((2, cap, n))
    parent = np.full((2, cap), -1, dtype=np.int64)
    sizes = np.empty(2, dtype=np.int64)
    for t in range(2):
        rows = start if t == 0 else goal
        for i in range(len(rows)):
            nodes[t, i] = rows[i]
            parent[t, i] = -1 if i == 0 else 0
        sizes[t] = len(rows)
    checks = 0
    a = 0
    q_rand = np.empty(n)
    while checks < max_checks:
        most = max_checks + 2 + len(start) + len(goal)
        if sizes.max() + 1 >= cap and cap < most:
            # A tree grows by at most one node a check: double the room, never past the budget.
            grown = min(2 * cap, most)
            more_nodes, more_parent = np.empty((2, grown, n)), np.full((2, grown), -1, dtype=np.int64)
            more_nodes[:, :cap], more_parent[:, :cap] = nodes, parent
            nodes, parent, cap = more_nodes, more_parent, grown
        for j in range(n):
            q_rand[j] = lower[j] + np.random.random() * (upper[j] - lower[j])
        status, ia, c = _extend(nodes, parent, sizes, a, q_rand, extend, step, max_checks - checks, S, poses, stack, pair_stack)
        checks += c
        if status != _TRAPPED:
            b = 1 - a
            q_new = nodes[a, ia].copy()
            st = _TRAPPED
            while checks < max_checks:
                st, ib, c = _extend(nodes, parent, sizes, b, q_new, extend, step, max_checks - checks, S, poses, stack, pair_stack)
                checks += c
                if st != _ADVANCED:
                    break
            if st == _REACHED:
                return _joined(nodes, parent, a, ia, parent[b, ib]), checks
        a = 1 - a
    return np.empty((0, n)), checks
