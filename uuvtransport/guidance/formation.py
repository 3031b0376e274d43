"""The formation's graph and geometry: rigidity matrix, nominal shape, scaling (method.md §2, §6).

Plain numpy: nothing here knows MuJoCo or MCAP.

Nodes 0..3 are the vehicles' hand points, a square counter-clockwise seen from
above (0: (+a, -a), 1: (+a, +a), 2: (-a, +a), 3: (-a, -a) about the payload
node, a = s · side / 2); node 4 is the payload node: the hook ("single"), or
the midpoint of the two hooks at (±h, 0, 0) ("double": vehicles 0, 1 on hook
A at +h, vehicles 2, 3 on hook B at -h, so each pair's cables stay on its own
side). The vehicle square is horizontal and lies above the payload node at
the height that makes every cable (hand point to its hook) exactly taut.

Edges (`EDGES`, in this order): the square's sides (0,1) (1,2) (2,3) (3,0),
the diagonal (0,2), then the vehicle-payload edges (0,4) (1,4) (2,4) (3,4):
3n - 6 = 9 edges, minimally rigid in 3-D.

Scaling (§6): the square scales by s (horizontally); the cables keep their
length, so the payload hangs lower as the square shrinks and the
vehicle-payload distances follow from taut cables, not from s · d⁰.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from uuvtransport.guidance.iff import Obstacle, ObstacleField
from uuvtransport.kernels import Bound
from uuvtransport.kernels.scale import (
    S_GEO_S,
    S_HEAD,
    S_MEASURED,
    S_S,
    S_SDOT,
    S_TARGET,
    S_W,
    SCALER_STATE,
    ScaleBuffers,
    ScalerConsts,
    WidthSearch,
    scale_state,
    scaler_update,
)
from uuvtransport.kernels.scale import free_half_width as _free_half_width

__all__ = [
    "EDGES",
    "Variant",
    "DegenerateFrameworkError",
    "rigidity_matrix",
    "rigidity_rank",
    "check_rigidity",
    "is_infinitesimally_rigid",
    "formation_edges",
    "edge_lengths",
    "FormationGeometry",
    "nominal_shape",
    "shape_at_scale",
    "ScaleState",
    "FormationScaler",
]

Variant = Literal["single", "double"]

EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [0, 4], [1, 4], [2, 4], [3, 4]], dtype=int)
EDGES.setflags(write=False)

# Unit square corners (x, y) in the node order above; multiply by a = s·side/2.
_CORNERS = np.array([[1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0]])


def rigidity_matrix(p: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """R(p) of eq. 11: (m, 3n), row k = (i, j) holds (p_i - p_j)ᵀ at node i and -(p_i - p_j)ᵀ at node j
    (`reference.geometry.rigidity_matrix` is its oracle)."""
    n, m = p.shape[0], edges.shape[0]
    R = np.zeros((m, 3 * n))
    for k, (i, j) in enumerate(edges):
        R[k, 3 * i : 3 * i + 3] = p[i] - p[j]
        R[k, 3 * j : 3 * j + 3] = p[j] - p[i]
    return R


def _clip(x: float, lo: float, hi: float) -> float:
    """float(np.clip(x, lo, hi)) for Python floats (lo ≤ hi), without the numpy call: NaN stays NaN."""
    return min(max(x, lo), hi) if x == x else x


class DegenerateFrameworkError(ValueError):
    """R Rᵀ has lost rank: the framework is not infinitesimally rigid (e.g. all nodes coplanar)."""


def _singular_values(p: np.ndarray, edges: np.ndarray) -> np.ndarray:
    return np.linalg.svd(rigidity_matrix(p, edges), compute_uv=False)


def rigidity_rank(p: np.ndarray, edges: np.ndarray, rtol: float = 1e-9) -> int:
    """Numerical rank of R(p) (eq. 11): singular values above rtol · (largest), p (n, 3) m, edges (m, 2)."""
    sv = _singular_values(p, edges)
    if sv.size == 0 or sv[0] == 0.0:
        return 0
    return int(np.sum(sv > rtol * sv[0]))


def is_infinitesimally_rigid(p: np.ndarray, edges: np.ndarray, rtol: float = 1e-9) -> bool:
    """True when rank R(p) = 3n - 6 (n ≥ 3 nodes in 3-D), p (n, 3) m, edges (m, 2)."""
    n = np.asarray(p).shape[0]
    return rigidity_rank(p, edges, rtol) == 3 * n - 6


def check_rigidity(p: np.ndarray, edges: np.ndarray, rtol: float = 1e-6) -> float:
    """Check that R Rᵀ is invertible (so R⁺ = Rᵀ (R Rᵀ)⁻¹ exists) and the framework is rigid.

    Args:
        p: (n, 3) node positions, m.
        edges: (m, 2) int node pairs.
        rtol: smallest singular value of R allowed, relative to the largest.

    Returns:
        The smallest singular value of R, m (a measure of how far from degenerate).

    Raises:
        DegenerateFrameworkError: rank R < min(m, 3n - 6), or σ_min / σ_max < rtol.
    """
    p = np.asarray(p, dtype=float)
    edges = np.asarray(edges, dtype=int)
    sv = _singular_values(p, edges)
    m, n = edges.shape[0], p.shape[0]
    need = min(m, 3 * n - 6)
    if sv.size < need or sv[0] == 0.0 or sv[need - 1] < rtol * sv[0]:
        smin = float(sv[need - 1]) if sv.size >= need else 0.0
        raise DegenerateFrameworkError(
            f"rigidity matrix has rank {rigidity_rank(p, edges)} < {need} (σ_min = {smin:.3g}): "
            "the framework is degenerate (e.g. all nodes coplanar); R Rᵀ is singular"
        )
    return float(sv[need - 1])


def formation_edges() -> np.ndarray:
    """(9, 2) int edges of the 5-node graph (see the module docstring), a writable copy of `EDGES`."""
    return EDGES.copy()


def edge_lengths(p: np.ndarray, edges: np.ndarray = EDGES) -> np.ndarray:
    """|p_i - p_j| per edge, p (n, 3) m -> (m,) m."""
    p = np.asarray(p, dtype=float)
    e = np.asarray(edges, dtype=int)
    return np.linalg.norm(p[e[:, 0]] - p[e[:, 1]], axis=1)


@dataclass(frozen=True)
class FormationGeometry:
    """The desired framework p*(s) for scale s: a horizontal vehicle square over taut cables.

    Attributes:
        side_m: the vehicle square's side at s = 1, m.
        cable_length_m: each cable's length, hand point to hook, m.
        variant: "single" (one hook) or "double" (two hooks at ±h on the payload's x axis).
        hook_half_spacing_m: h, m (must be 0 for "single").
        min_scale: the smallest s the geometry is checked for (cables reachable).
    """

    side_m: float
    cable_length_m: float
    variant: Variant = "single"
    hook_half_spacing_m: float = 0.0
    min_scale: float = 0.3

    def __post_init__(self) -> None:
        if self.variant not in ("single", "double"):
            raise ValueError(f"variant must be 'single' or 'double', got {self.variant!r}")
        if self.variant == "single" and self.hook_half_spacing_m != 0.0:
            raise ValueError("variant 'single' has one hook: hook_half_spacing_m must be 0")
        if self.side_m <= 0 or self.cable_length_m <= 0 or self.hook_half_spacing_m < 0:
            raise ValueError("side_m and cable_length_m must be > 0, hook_half_spacing_m >= 0")
        if not 0.0 < self.min_scale <= 1.0:
            raise ValueError("min_scale must lie in (0, 1]")
        # h_z² is concave in a, so its minimum over [a(s_min), a(1)] is at an end.
        for s in (self.min_scale, 1.0):
            if self._height_sq(s) <= (0.05 * self.cable_length_m) ** 2:
                raise ValueError(
                    f"cable_length_m = {self.cable_length_m} m is too short for a square of side "
                    f"{s * self.side_m:g} m with hooks at ±{self.hook_half_spacing_m} m: "
                    "the vehicles would not sit above the payload"
                )

    @property
    def edges(self) -> np.ndarray:
        """(9, 2) int edges."""
        return EDGES

    @property
    def hook_of_vehicle(self) -> np.ndarray:
        """(4,) int: which hook each vehicle's cable holds (0 = A at +h, 1 = B at -h)."""
        return np.zeros(4, dtype=int) if self.variant == "single" else np.array([0, 0, 1, 1])

    def hooks(self) -> np.ndarray:
        """(1, 3) or (2, 3) hook positions relative to the payload node, m."""
        h = self.hook_half_spacing_m
        return np.zeros((1, 3)) if self.variant == "single" else np.array([[h, 0.0, 0.0], [-h, 0.0, 0.0]])

    def _height_sq(self, s: float) -> float:
        a = 0.5 * s * self.side_m
        h = self.hook_half_spacing_m
        return self.cable_length_m**2 - (a - h) ** 2 - a**2

    def height(self, s: float) -> float:
        """Height of the vehicle square above the payload node at scale s, m (taut cables)."""
        return math.sqrt(self._height_sq(s))

    def horizontal_radius(self, s: float = 1.0) -> float:
        """The hand points' horizontal distance from the payload node at scale s, m (half the diagonal)."""
        return s * self.side_m / math.sqrt(2.0)

    def shape(self, s: float = 1.0) -> np.ndarray:
        """(5, 3) desired node positions relative to the payload node at scale s, m."""
        a = 0.5 * s * self.side_m
        p = np.zeros((5, 3))
        p[:4, :2] = a * _CORNERS
        p[:4, 2] = self.height(s)
        return p

    def lengths(self, s: float = 1.0) -> np.ndarray:
        """(9,) desired edge lengths d_ij(s), m, in `EDGES` order.

        Square sides s·side, diagonal s·side·√2; vehicle-payload
        sqrt(2a² + h_z²) = sqrt(L² + 2 a h - h²) with a = s·side/2 (taut cables).
        """
        a = 0.5 * s * self.side_m
        h = self.hook_half_spacing_m
        dvp = math.sqrt(self.cable_length_m**2 + 2.0 * a * h - h * h)
        sd = s * self.side_m
        return np.array([sd, sd, sd, sd, sd * math.sqrt(2.0), dvp, dvp, dvp, dvp])

    def dlengths_ds(self, s: float = 1.0) -> np.ndarray:
        """(9,) ∂d_ij/∂s, m, so that ḋ = (∂d/∂s) ṡ.

        Sides: side; diagonal: side·√2; vehicle-payload: h · side / (2 d_vp)
        (zero for one hook: all cables meet at the payload node).
        """
        d = self.lengths(s)
        h = self.hook_half_spacing_m
        dvp = h * self.side_m / (2.0 * d[5])
        sd = self.side_m
        return np.array([sd, sd, sd, sd, sd * math.sqrt(2.0), dvp, dvp, dvp, dvp])

    def cable_lengths(self, s: float = 1.0) -> np.ndarray:
        """(4,) |hand point i - its hook| at scale s, m (equals cable_length_m: a check)."""
        p = self.shape(s)
        return np.linalg.norm(p[:4] - self.hooks()[self.hook_of_vehicle], axis=1)


def nominal_shape(
    side_m: float, cable_length_m: float, variant: Variant = "single", hook_half_spacing_m: float = 0.0
) -> np.ndarray:
    """(5, 3) the desired framework at s = 1 relative to the payload node, m (taut cables)."""
    return FormationGeometry(side_m, cable_length_m, variant, hook_half_spacing_m, min_scale=1.0).shape(1.0)


def shape_at_scale(
    s: float,
    side_m: float,
    cable_length_m: float,
    variant: Variant = "single",
    hook_half_spacing_m: float = 0.0,
) -> np.ndarray:
    """(5, 3) the desired framework at scale s relative to the payload node, m: square × s, cables taut."""
    g = FormationGeometry(side_m, cable_length_m, variant, hook_half_spacing_m, min_scale=min(1.0, s))
    return g.shape(s)


@dataclass(frozen=True)
class ScaleState:
    """The scaler's output at one tick.

    Attributes:
        s: scale, in [s_min, 1].
        s_dot: ṡ, 1/s.
        d: (9,) desired edge lengths d_ij(s), m.
        d_dot: (9,) ḋ_ij = (∂d/∂s) ṡ, m/s.
        shape: (5, 3) desired nodes relative to the payload node, m.
        target: the scale the free width asks for now.
        half_width_m: the smallest lateral free distance seen in the lookahead, m (inf if unobstructed).
    """

    s: float
    s_dot: float
    d: np.ndarray
    d_dot: np.ndarray
    shape: np.ndarray
    target: float
    half_width_m: float


class FormationScaler:
    """Decides s(t) from the obstacles ahead, with bounded ṡ and s̈ (method.md §6, paper 5.3).

    Decision rule, every tick: along the waypoint's direction of travel ĥ, take
    `n_lookahead` points from r₁ behind the waypoint (r₁ = horizontal radius
    at s = 1, so the formation's tail clears before it grows) to
    |v_v| · T + r₁ ahead, where T is the time the filter needs to go from s to
    s_min (so shrinking finishes before the passage); the lookahead stops at
    the first point inside an obstacle (the path will bend there). From each
    point, horizontal rays across the travel (±ẑ × ĥ; ±x and ±y when travel
    is vertical) find the free distance w to the nearest real obstacle surface
    (sampled every `ray_step_m`, rounded down, capped at r₁ + margin). The
    formation fits when r₁ · s + margin ≤ w, so the target is
    clip(min over points of (w - margin) / r₁, s_min, 1).

    Filter: ṡ_des = clip(k (target - s), ±ṡ_max); ṡ moves towards ṡ_des by at
    most s̈_max · dt per tick; s is kept in [s_min, 1]. So s and ṡ are
    continuous: |Δs| ≤ ṡ_max dt and |Δṡ| ≤ s̈_max dt per tick.

    Args:
        geometry: the formation.
        obstacles: the real obstacles (not inflated).
        margin_m: clearance wanted between hand points and obstacle surfaces, m.
        s_min: smallest scale.
        max_rate_per_s: ṡ_max, 1/s.
        max_accel_per_s2: s̈_max, 1/s².
        gain_per_s: k, 1/s.
        n_lookahead: number of lookahead points.
        ray_step_m: ray sampling step, m.
    """

    def __init__(
        self,
        geometry: FormationGeometry,
        obstacles: list[Obstacle] | tuple[Obstacle, ...],
        margin_m: float = 0.3,
        s_min: float = 0.5,
        max_rate_per_s: float = 0.1,
        max_accel_per_s2: float = 0.1,
        gain_per_s: float = 1.0,
        n_lookahead: int = 8,
        ray_step_m: float = 0.1,
    ) -> None:
        if not 0.0 < s_min <= 1.0 or s_min < geometry.min_scale - 1e-12:
            raise ValueError(f"s_min = {s_min} must lie in [geometry.min_scale = {geometry.min_scale}, 1]")
        if max_rate_per_s <= 0 or max_accel_per_s2 <= 0 or gain_per_s <= 0 or ray_step_m <= 0:
            raise ValueError("rates, gain and ray step must be > 0")
        self.geometry = geometry
        self.field = ObstacleField(tuple(obstacles))
        self.margin_m = float(margin_m)
        self.s_min = float(s_min)
        self.max_rate = float(max_rate_per_s)
        self.max_accel = float(max_accel_per_s2)
        self.gain = float(gain_per_s)
        self.n_lookahead = int(n_lookahead)
        self.ray_step_m = float(ray_step_m)
        self.r1 = geometry.horizontal_radius(1.0)
        self._w_cap = self.r1 + self.margin_m
        self._bound = np.linalg.norm(self.field.size, axis=1) if len(self.field) else np.zeros(0)
        n_ray = max(1, math.ceil(self._w_cap / self.ray_step_m))
        self._ray_t = self.ray_step_m * np.arange(1, n_ray + 1)  # (M,) distances along a ray
        # The kernel's fixed data (kernels.scale.WidthSearch): the free distance for each index of the
        # first blocked sample (M: none blocked, w_cap), the bounding boxes with a margin for rounding,
        # the lookahead's sample indices and the rays for vertical travel.
        f = self.field
        self._search = WidthSearch(
            reach=self._bound + self._w_cap,
            box=f.size * (1.0 + 1e-9) + 1e-9,
            ray_t=self._ray_t,
            free_of=np.concatenate([[0.0], self._ray_t[:-1], [self._w_cap]]),
            inv_size=f.arrays.inv_size,
            w=f.arrays.w,
        )
        # Time the filter needs from 1 to s_min: ramp up to ṡ_max, cruise, and the gain's tail.
        self._t_shrink = (1.0 - self.s_min) / self.max_rate + self.max_rate / self.max_accel + 1.0 / self.gain
        g = geometry
        # the kernels' view (kernels.scale): settings, geometry, the running state and the framework
        self.consts = ScalerConsts(
            margin=self.margin_m,
            s_min=self.s_min,
            max_rate=self.max_rate,
            max_accel=self.max_accel,
            gain=self.gain,
            r1=self.r1,
            t_shrink=self._t_shrink,
            look_i=np.arange(0, self.n_lookahead).astype(float),
            xy_lines=np.array([[1.0, 0, 0], [0, 1.0, 0]]),
            xy_dirs=np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]]),
            has_obstacles=bool(len(self.field)),
            side=float(g.side_m),
            length_sq=float(g.cable_length_m) ** 2,  # Python's `**`, as FormationGeometry computes it
            hook=float(g.hook_half_spacing_m),
            sqrt2=math.sqrt(2.0),
            exponent=np.array([2.0]),
            corners=_CORNERS.copy(),
        )
        self.state_vector = np.zeros(SCALER_STATE)
        self.state_vector[S_GEO_S] = math.nan  # the s that the framework cache holds (none yet)
        self.buffers = ScaleBuffers(
            np.empty(9), np.empty(9), np.empty((5, 3)), np.empty(9), np.empty(9), np.empty((5, 3))
        )
        self._update = Bound(scaler_update)  # bound at the first call (the compiled tick may run it instead)
        self._state = Bound(scale_state)
        self.reset()

    @property
    def s(self) -> float:
        """The current scale, in [s_min, 1]."""
        return float(self.state_vector[S_S])

    @property
    def s_dot(self) -> float:
        """ṡ, 1/s."""
        return float(self.state_vector[S_SDOT])

    def reset(self, s: float = 1.0) -> None:
        """Start again at scale s with ṡ = 0."""
        st = self.state_vector
        st[S_S] = float(np.clip(s, self.s_min, 1.0))
        st[S_SDOT] = 0.0
        st[S_HEAD : S_HEAD + 3] = (1.0, 0.0, 0.0)
        st[S_W] = math.inf
        st[S_TARGET] = 1.0
        st[S_MEASURED] = 0.0

    def _scale_state(self, target: float, half_width_m: float) -> ScaleState:
        b = self.buffers
        return ScaleState(
            self.s, self.s_dot, b.d.copy(), b.d_dot.copy(), b.shape.copy(), target, half_width_m
        )

    def state(self, target: float = 1.0, half_width_m: float = math.inf) -> ScaleState:
        """The current ScaleState (d, ḋ and shape at the current s, ṡ)."""
        self._state(self.state_vector, self.consts, self.buffers)
        return self._scale_state(target, half_width_m)

    def free_half_width(self, p_v: np.ndarray, v_v: np.ndarray, t: float) -> float:
        """The smallest lateral free distance ahead of waypoint p_v (3,) m moving at v_v (3,) m/s, m
        (`kernels.scale.free_half_width`)."""
        return float(
            _free_half_width(self.state_vector, self.consts, self._search, self.field.centers(t),
                             np.ascontiguousarray(p_v, dtype=float), np.ascontiguousarray(v_v, dtype=float))
        )  # fmt: skip

    def update(
        self, p_v: np.ndarray, v_v: np.ndarray, t: float, dt: float, measure: bool = True
    ) -> ScaleState:
        """One tick: decide the target from the obstacles at time t and advance s by dt
        (`kernels.scale.scaler_update`).

        Args:
            p_v: (3,) waypoint, m.
            v_v: (3,) waypoint velocity, m/s.
            t: time, s (obstacle positions are taken at t).
            dt: tick, s.
            measure: re-measure the free width ahead (else keep the last target; the filter still runs).

        Returns:
            The ScaleState after the tick.
        """
        st = self.state_vector
        p = np.ascontiguousarray(p_v, dtype=np.float64)
        v = np.ascontiguousarray(v_v, dtype=np.float64)
        self._update(st, self.consts, self._search, self.field.centers(t), p, v, float(dt), bool(measure),
                     self.buffers)  # fmt: skip
        return self._scale_state(float(st[S_TARGET]), float(st[S_W]))
