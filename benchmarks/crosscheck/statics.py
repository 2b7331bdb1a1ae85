"""The static law of packrelax (src/contact/hertz_mindlin.hpp at v = 0, dt = 0) evaluated on a peer
code's frame, and packrelax's stopping criteria (src/explicit/dem.cpp, DemSystem::residuals).

Per contact of spheres a, b (radii R_a, R_b, centres x_a, x_b), r = |x_a - x_b|, overlap xi = R_a + R_b - r,
n = (x_a - x_b)/r, R* = R_a R_b/(R_a + R_b), E* = E/(2(1 - nu^2)), G* = G/(2(2 - nu)), G = E/(2(1 + nu)):
  F_n = (4/3) E* sqrt(R*) xi^{3/2}                      (the elastic normal force, no dashpot)
  F_s = -8 G* sqrt(R* xi) xi_t                          (xi_t: the peer's stored tangential spring,
                                                          brought into the tangent plane, length kept)
  |F_s| <= mu F_n (rescaled onto the cap)              force on a: F_n n + F_s, on b the opposite
  torque on a: -(R_a - xi/2) n x F_s, on b: -(R_b - xi/2) n x F_s
Criteria over the mobile spheres, <|F_c|> the mean |F_n n + F_s| over contacts with a mobile sphere:
  max force ratio  max_i |F_i + m_i g| / <|F_c|>     mean force ratio <|F_i + m_i g|> / <|F_c|>
  max torque ratio max_i |T_i| / (<|F_c|> R_i)       kinetic energy   E_kin / E_el
with E_kin = sum 1/2 m v^2 + 1/2 (2/5 m R^2) w^2 and E_el = sum 0.4 k_n xi^{5/2} + 0.5 k_t sqrt(xi) |xi_t|^2.
"""
import numpy as np


def moduli(setup):
    E, nu = setup["youngs"], setup["poisson"]
    G = E / (2.0 * (1.0 + nu))
    return E / (2.0 * (1.0 - nu * nu)), G / (2.0 * (2.0 - nu))


def index_of(ids):
    order = np.argsort(ids)
    return order, ids[order]


def lookup(ids_sorted, order, q):
    k = np.searchsorted(ids_sorted, q)
    if np.any(k >= len(ids_sorted)) or np.any(ids_sorted[np.minimum(k, len(ids_sorted) - 1)] != q):
        raise RuntimeError("a contact names a sphere id that is not in the frame")
    return order[k]


def evaluate(setup, ids, x, v, w, a, b, spring):
    """The static state of a frame; ids/x/v/w per sphere, a/b/spring per contact (spring = xi_t)."""
    # positions etc. in packrelax's sphere order (setup["ids"])
    order, ids_sorted = index_of(ids)
    rows = lookup(ids_sorted, order, setup["ids"])
    x, v, w = x[rows], v[rows], w[rows]
    ref_order, ref_sorted = index_of(setup["ids"])
    ia, ib = lookup(ref_sorted, ref_order, a), lookup(ref_sorted, ref_order, b)
    fixed = setup["fixed"]
    keep = ~(fixed[ia] & fixed[ib])
    ia, ib, spring = ia[keep], ib[keep], spring[keep]
    R = setup["radius"]
    Es, Gs = moduli(setup)
    Rs = 0.5 * R
    mu = setup["friction"]
    d = x[ia] - x[ib]
    r = np.linalg.norm(d, axis=1)
    xi = 2.0 * R - r
    touch = xi > 0
    ia, ib, spring, d, r, xi = ia[touch], ib[touch], spring[touch], d[touch], r[touch], xi[touch]
    n = d / r[:, None]
    s = spring.copy()
    l0 = np.linalg.norm(s, axis=1)
    s -= np.sum(s * n, axis=1)[:, None] * n
    l1 = np.linalg.norm(s, axis=1)
    scale = np.where(l1 > 0, l0 / np.where(l1 > 0, l1, 1.0), 1.0)
    s *= scale[:, None]
    kn = 4.0 / 3.0 * Es * np.sqrt(Rs)
    kt = 8.0 * Gs * np.sqrt(Rs)
    sq = np.sqrt(xi)
    fn = kn * xi * sq
    fs = -(kt * sq)[:, None] * s
    fsn = np.linalg.norm(fs, axis=1)
    cap = mu * fn
    over = fsn > cap
    fs[over] *= (cap[over] / fsn[over])[:, None]
    s[over] *= (cap[over] / fsn[over])[:, None]
    f = fn[:, None] * n + fs
    lever = R - 0.5 * xi
    tq = -lever[:, None] * np.cross(n, fs)
    N = len(setup["ids"])
    mass = setup["density"] * 4.0 / 3.0 * np.pi * R ** 3
    F = np.zeros((N, 3))
    T = np.zeros((N, 3))
    np.add.at(F, ia, f)
    np.add.at(F, ib, -f)
    np.add.at(T, ia, tq)
    np.add.at(T, ib, tq)
    mob = ~fixed
    F[mob] += mass * setup["gravity"]
    mean_fc = float(np.mean(np.linalg.norm(f, axis=1))) if len(f) else float("nan")
    fm = np.linalg.norm(F[mob], axis=1)
    tm = np.linalg.norm(T[mob], axis=1) / R
    ekin = float(np.sum(0.5 * mass * np.sum(v[mob] ** 2, axis=1))
                 + np.sum(0.5 * 0.4 * mass * R * R * np.sum(w[mob] ** 2, axis=1)))
    eel = float(np.sum(0.4 * kn * xi * xi * sq + 0.5 * kt * sq * np.sum(s * s, axis=1)))
    criteria = {
        "max_force_ratio": float(fm.max() / mean_fc) if len(f) else float("inf"),
        "mean_force_ratio": float(fm.mean() / mean_fc) if len(f) else float("inf"),
        "max_torque_ratio": float(tm.max() / mean_fc) if len(f) else float("inf"),
        "kinetic_energy_ratio": ekin / eel if eel > 0 else float("inf"),
    }
    ids_ref = setup["ids"]
    return {
        "ids": ids_ref,
        "x": x,
        "contacts": {"a": ids_ref[ia], "b": ids_ref[ib], "fn": fn, "ft": np.linalg.norm(fs, axis=1)},
        "criteria": criteria,
    }


def criteria_met(c, max_force_ratio, mean_force_ratio, kinetic_energy_ratio):
    ok = (c["max_force_ratio"] <= max_force_ratio and c["mean_force_ratio"] <= mean_force_ratio
          and c["max_torque_ratio"] <= max_force_ratio)
    if kinetic_energy_ratio > 0:
        ok = ok and c["kinetic_energy_ratio"] <= kinetic_energy_ratio
    return bool(ok)
