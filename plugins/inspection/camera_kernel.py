"""Compiled (numba) camera step: the perception cone, the binary ray test and the Blinn-Phong
test of every (copy, point) pair in one pass, without (E, N) temporaries.

The same arithmetic as the numpy functions it replaces in the camera (`geometry.in_view`,
`illumination.binary_lit`, `illumination.blinn_phong_usable`), which stay as the readable
references the tests hold it to, pair for pair. The cone and the shadow are computed for every
pair in a branch-free loop (vectorised by the compiler); the Blinn-Phong test only for the pairs
in view, lit and not yet inspected. Equality assumes numpy's float power and the C library's
`pow` agree, as they do on this project's machines for the experiments' shininess (numpy
special-cases exponents 2 and 0.5, and has its own AVX-512 power).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def _usable_light(diffuse_term, n_dot_h, coeffs, shininess, too_dark, too_bright, faint_below):  # pragma: no cover
    """`blinn_phong_usable` from a pair's max(L.N, 0) and N.H (`inspect_pairs` computes them
    with `blinn_phong_intensity`'s arithmetic, statement for statement): every
    distinct channel within [too_dark, too_bright]. The specular power is skipped where a
    channel is too bright without it (the term only adds, and a rounded sum never falls below a
    summand), and where n.h <= faint_below (`_faint_below`: the highlight there is too faint to
    push any channel past too_bright) while every channel is at least too_dark without it:
    usable either way."""
    for c in range(coeffs.shape[0]):
        if min(coeffs[c, 0] + coeffs[c, 1] * diffuse_term, 1.0) > too_bright:
            return False
    if n_dot_h <= faint_below and diffuse_term <= 1.0 + 1e-9:  # False for NaN
        dark = False
        for c in range(coeffs.shape[0]):
            dark |= not (coeffs[c, 0] + coeffs[c, 1] * diffuse_term >= too_dark)
        if not dark:
            return True
    specular_term = max(n_dot_h, 0.0) ** shininess
    for c in range(coeffs.shape[0]):
        intensity = coeffs[c, 0] + coeffs[c, 1] * diffuse_term + coeffs[c, 2] * specular_term
        intensity = min(max(intensity, 0.0), 1.0)
        if not (too_dark <= intensity <= too_bright):  # NaN is unusable, as in the reference
            return False
    return True


@njit(cache=True, nogil=True)
def _faint_below(coeffs, shininess, too_dark, too_bright):  # pragma: no cover - compiled
    """A bound h0 on n.h below which the specular term cannot lift any channel past too_bright:
    for every channel with k_s > 0, k_a + k_d d + k_s h^shininess stays below too_bright by at
    least 1e-7 of its room (too_bright - k_a - k_d (1 + 1e-9), at least 1e-6) for every
    0 <= d <= 1 + 1e-9 and 0 <= h <= h0: a margin no rounding of the sum or of the power (within
    a few units in the last place) can use up. -1 (no such h) where a coefficient is negative or
    NaN, too_dark is above 1, or a channel has too little room."""
    if not (too_dark <= 1.0):  # the shortcut compares the unclipped sum with too_dark
        return -1.0
    room = np.inf
    for c in range(coeffs.shape[0]):
        ka, kd, ks = coeffs[c, 0], coeffs[c, 1], coeffs[c, 2]
        if not (ka >= 0.0 and kd >= 0.0 and ks >= 0.0):  # negative or NaN (inf * 0)
            return -1.0
        if ks > 0.0:
            headroom = too_bright - (ka + kd * (1.0 + 1e-9))
            if not (headroom >= 1e-6):
                return -1.0
            room = min(room, headroom / ks)
    if not (0.0 < room < np.inf):
        return -1.0
    h0 = room ** (1.0 / shininess) * (1.0 - 1e-6 / max(shininess, 1.0))
    if not (h0 ** shininess <= room * (1.0 - 1e-7)):  # the margin, checked with the power itself
        return -1.0
    return h0


@njit(cache=True, nogil=True, inline="always")
def _seen(i, px, py, pz, c, ax, ay, az, sx, sy, sz, r2, eps, sun_distance):  # pragma: no cover - compiled
    """1 where point i is in the cone seen from (ax, ay, az) and not shadowed under the Sun
    direction (sx, sy, sz) (`geometry.in_view`, `illumination.binary_lit`), else 0; c[i] is
    |p_i|^2 - r^2. Branch-free, so that a loop over i vectorises."""
    in_view = ax * px[i] + ay * py[i] + az * pz[i] >= r2
    b = sx * px[i] + sy * py[i] + sz * pz[i]
    disc = b * b - c[i]
    root = np.sqrt(max(disc, 0.0))
    shadowed = (disc > 0.0) & (root - b > eps) & (-b - root <= sun_distance)
    return np.uint8(in_view & ~shadowed)


@njit(cache=True, nogil=True)
def inspect_pairs(points, positions, sun_dirs, radius, sun_distance, inspected, blinn_phong, coeffs, shininess,
                  too_dark, too_bright):  # pragma: no cover - compiled
    """Mark inspected (E, N) in place: in the cone of positions (E, 3), lit by sun_dirs (E, 3)
    and, when `blinn_phong`, usable under the distinct channel coefficients coeffs (C, 3) of
    (ambient, diffuse, specular). Returns the inspected count per copy (E,) as float.

    Per copy, one branch-free pass over the points (which the compiler turns into vector
    instructions) gives the points in the cone and lit; the binary model marks them. For
    Blinn-Phong those not yet inspected (the candidates: a few per copy on most steps) are listed
    without a branch per flag (eight flags at a time; a branch on each sparse flag mispredicts),
    and the test then runs on the list, all copies' together. The flags are handled as bytes (a
    view of the bool rows): numba's bool arithmetic does not vectorise.

    The shadow test by its sign: when the points lie on the sphere to within |c| <= eps^2 / 4,
    `_seen`'s shadow test gives, in floating point, `b < -eps` (b = s.p_i) wherever
    eps < |b| <= decisive = min(sun_distance, eps / (8 u), 1e150), u = 2^-53, provided b^2 can
    neither underflow nor overflow there (eps^2 > 1e-290) and sun_distance > 0:
    - b < -eps: b^2 > eps^2 > |c|, so disc > 0; root - b = root + |b| rounds to at least
      |b| > eps; -b - root rounds to at most |b| <= sun_distance: shadowed;
    - b > eps: root exceeds b by at most |c| / (2 b) + 2 u b + rounding < eps / 2, so
      root - b > eps fails: lit.
    A copy with any other point (|b| <= eps: within eps of the terminator; |b| > decisive; NaN)
    runs `_seen`, the reference's arithmetic with its square root, instead: the same flags
    either way, about 1.6x faster for the binary model."""
    n = points.shape[0]
    px, py, pz = points[:, 0].copy(), points[:, 1].copy(), points[:, 2].copy()
    c = np.empty(n)  # ray_sphere_hits' |o - c0|^2 - r^2 of each point
    r2 = radius * radius
    eps = 1e-6 * radius  # ray_sphere_hits' default tolerance
    # the sign test's conditions: b^2 neither underflows (eps^2 far above the subnormals) nor
    # overflows (|b| <= 1e150), and a real, positive Sun distance
    on_sphere = eps * eps > 1e-290 and sun_distance > 0.0
    for i in range(n):
        c[i] = (px[i] * px[i] + py[i] * py[i] + pz[i] * pz[i]) - radius * radius
        on_sphere &= abs(c[i]) <= 0.25 * eps * eps  # the points lie on the sphere: the sign test holds
    decisive = min(sun_distance, eps / (8.0 * 2.0 ** -53), 1e150)
    faint_below = _faint_below(coeffs, shininess, too_dark, too_bright) if blinn_phong else -1.0
    seen = np.zeros(8 * ((n + 7) // 8), dtype=np.uint8)  # the flags beyond n stay 0
    words = seen.view(np.uint64)
    counts = np.empty(positions.shape[0])
    # the Blinn-Phong candidates (seen, not yet inspected), listed as (copy, point) pairs, grown
    # as needed (a few per copy on most steps), and the scratch list of a copy's words that hold one
    capacity = max(positions.shape[0], seen.shape[0]) if blinn_phong else 0
    candidate_copy, candidate_point = np.empty(capacity, dtype=np.int64), np.empty(capacity, dtype=np.int64)
    held = np.empty(words.shape[0], dtype=np.int64)
    listed = 0
    for e in range(positions.shape[0]):
        ax, ay, az = positions[e, 0], positions[e, 1], positions[e, 2]
        sx, sy, sz = sun_dirs[e, 0], sun_dirs[e, 1], sun_dirs[e, 2]
        row = inspected[e].view(np.uint8)
        undecided = 0
        if on_sphere:
            for i in range(n):
                in_view = ax * px[i] + ay * py[i] + az * pz[i] >= r2
                b = sx * px[i] + sy * py[i] + sz * pz[i]
                magnitude = abs(b)
                undecided += np.int64((magnitude <= eps) | (magnitude > decisive) | (b != b))  # b != b: NaN
                seen[i] = np.uint8(in_view & (b > 0.0))
        if undecided or not on_sphere:
            for i in range(n):
                seen[i] = _seen(i, px, py, pz, c, ax, ay, az, sx, sy, sz, r2, eps, sun_distance)
        count = 0
        if blinn_phong:
            pending = 0  # candidates: seen and not yet inspected (most copies have a few or none)
            for i in range(n):  # and the count of the points inspected before
                flag = row[i]
                candidate = seen[i] & (flag ^ np.uint8(1))
                seen[i] = candidate
                pending += candidate
                count += flag
            if pending:  # listed without a branch on each flag (a few candidates among n: branches mispredict)
                words_held = 0
                for w in range(words.shape[0]):
                    held[words_held] = w
                    words_held += words[w] != 0
                if listed + 8 * words_held > capacity:  # each held word writes 8 entries
                    capacity = max(2 * capacity, listed + 8 * words_held)
                    candidate_copy = _grown(candidate_copy, listed, capacity)
                    candidate_point = _grown(candidate_point, listed, capacity)
                for h in range(words_held):
                    for i in range(8 * held[h], 8 * held[h] + 8):  # i >= n: flag 0, written, not counted
                        candidate_copy[listed], candidate_point[listed] = e, i
                        listed += seen[i]
        else:
            for i in range(n):
                flag = row[i] | seen[i]
                row[i] = flag
                count += flag
        counts[e] = count
    # the Blinn-Phong test of every listed candidate, all copies' together: the dot products
    # gathered, then the rest of `blinn_phong_intensity`'s geometry in a loop the compiler
    # vectorises (the divisions and square roots are most of the cost), then the decision
    p_dot_pa, l_dot_sun, pa2, sun_dot_pa = np.empty(listed), np.empty(listed), np.empty(listed), np.empty(listed)
    for k in range(listed):  # the dot products of each pair, gathered
        e, i = candidate_copy[k], candidate_point[k]
        ax, ay, az = positions[e, 0], positions[e, 1], positions[e, 2]
        sx, sy, sz = sun_dirs[e, 0], sun_dirs[e, 1], sun_dirs[e, 2]
        pa2[k] = ax * ax + ay * ay + az * az
        sun_dot_pa[k] = sx * ax + sy * ay + sz * az
        p_dot_pa[k] = ax * px[i] + ay * py[i] + az * pz[i]
        l_dot_sun[k] = sx * px[i] + sy * py[i] + sz * pz[i]
    diffuse_terms, n_dot_hs = np.empty(listed), np.empty(listed)
    for k in range(listed):  # contiguous: the square roots and divisions as vector instructions
        l_dot_n = l_dot_sun[k] / radius
        sq = pa2[k] - 2.0 * p_dot_pa[k] + radius * radius
        dist = np.sqrt(max(sq, 1e-300))
        n_dot_v = (p_dot_pa[k] / radius - radius) / dist
        l_dot_v = (sun_dot_pa[k] - radius * l_dot_n) / dist
        half_norm = np.sqrt(max(2.0 + 2.0 * l_dot_v, 1e-300))
        diffuse_terms[k] = max(l_dot_n, 0.0)
        n_dot_hs[k] = (l_dot_n + n_dot_v) / half_norm
    for k in range(listed):
        if _usable_light(diffuse_terms[k], n_dot_hs[k], coeffs, shininess, too_dark, too_bright, faint_below):
            inspected[candidate_copy[k], candidate_point[k]] = True
            counts[candidate_copy[k]] += 1.0
    return counts


@njit(cache=True, nogil=True)
def _grown(a, used, capacity):  # pragma: no cover - compiled
    """A new array of `capacity` holding a's first `used` entries."""
    out = np.empty(capacity, dtype=a.dtype)
    out[:used] = a[:used]
    return out


@njit(cache=True, nogil=True)
def clear_started(inspected, started):  # pragma: no cover - compiled
    """`inspected[started] = False` in one compiled pass: the copies that start anew have seen nothing."""
    for e in range(started.shape[0]):
        if started[e]:
            inspected[e, :] = False


def count_outputs(count, started, rewarded, n):
    """From the inspected counts (E,) after a step: new_points (a start: all it saw, since none
    was paid yet; else those since the last reward), inspected_fraction (count / n) and
    remaining (n - count), as new arrays; `rewarded` (E,) becomes what is now paid for (0 at a
    start), in place. The numpy statements of `count_outputs_reference`, element by element, in
    one compiled pass that fills arrays numpy made (a compiled function's new arrays cost more
    to hand back)."""
    size = count.shape[0]
    new_points, fraction, remaining = np.empty(size), np.empty(size), np.empty(size)
    _count_outputs(count, started, rewarded, float(n), new_points, fraction, remaining)
    return new_points, fraction, remaining


@njit(cache=True, nogil=True)
def _count_outputs(count, started, rewarded, n, new_points, fraction, remaining):  # pragma: no cover - compiled
    for e in range(count.shape[0]):
        new_points[e] = count[e] if started[e] else count[e] - rewarded[e]
        rewarded[e] = 0.0 if started[e] else count[e]
        fraction[e] = count[e] / n
        remaining[e] = n - count[e]


def count_outputs_reference(count, started, rewarded, n):
    """`count_outputs` in numpy (returns the new `rewarded` instead of writing it)."""
    return (np.where(started, count, count - rewarded), count / n, n - count), np.where(started, 0.0, count)
