"""The peer codes of crosscheck.py: LIGGGHTS 3.8 and LAMMPS, each driven through its standard input,
one `run` per chunk, with the positions, velocities and contact records dumped at the end of each.

Both get packrelax's spheres at their input positions, type 1 mobile (integrated by nve/sphere), type
2 fixed (`fix freeze`: never moved, and, in both codes' m*, a frozen partner is infinitely heavy as in
packrelax), fixed-fixed pairs excluded, the same diameter, density, E, nu, mu, gravity (mobile spheres)
and time step, zero initial velocities.

LIGGGHTS: `pair_style gran model hertz tangential history` (tangential damping on, limitForce off),
coefficientRestitution e. Its contact records (compute pair/gran/local) carry the stored tangential
spring, so the static law is evaluated on it directly.

LAMMPS: `pair_style granular`, `hertz/material E e' nu tangential mindlin NULL x_t mu damping tsuji`.
Its normal dashpot is alpha(e') sqrt(m* k_n a) with k_n a = (4/3) E* sqrt(R* xi); LIGGGHTS's is
2 sqrt(5/6) |beta| sqrt(2 E* sqrt(R* xi) m*), beta = ln e / sqrt(ln^2 e + pi^2), i.e. the same form with
alpha = sqrt(5) |beta|. e' is the root of LAMMPS's alpha(e') polynomial at that alpha, and
x_t = sqrt(4 G*/E*) makes the tangential dashpot LIGGGHTS's 2 sqrt(5/6) |beta| sqrt(8 G* sqrt(R* xi) m*).
LAMMPS dumps no spring; its contact records give the tangential force F_t (spring + dashpot, capped),
and the spring force is F_t + c_t v_t (exact for mindlin, whose cap rewinds the spring to that value),
with v_t from the dumped velocities.
"""
import math
import os
import subprocess
import time

import numpy as np

import run_liggghts  # the LIGGGHTS data-file writer of the explicit-route benchmark (benchmarks/liggghts)
import statics

LIGGGHTS_DECK = """\
# LIGGGHTS 3.8 deck written by benchmarks/crosscheck/peers.py
{header}read_data       relax.data
group           mobile type 1
group           fixed type 2
neighbor        {skin} bin
neigh_modify    delay 0 every 1 check yes exclude group fixed fixed
{material_and_law}timestep        {dt}
fix             grav mobile gravity {g} vector {gx} {gy} {gz}
fix             integr mobile nve/sphere
fix             frz fixed freeze
velocity        all set 0.0 0.0 0.0
# pair-local records: pos (6) id (3) force (3) history = tangential spring (3) delta (1)
compute         pgl all pair/gran/local pos id force history delta
dump            dc all local {chunk} contacts.*.txt {cols}
dump_modify     dc format "{cfmt}"
dump            da all custom {chunk} atoms.*.txt id type x y z vx vy vz omegax omegay omegaz
dump_modify     da format "%d %d{afmt}"
thermo          {chunk}
"""

LAMMPS_DECK = """\
# LAMMPS deck written by benchmarks/crosscheck/peers.py
units           si
atom_style      sphere
atom_modify     map array
boundary        f f f
newton          off
comm_modify     vel yes
read_data       relax.data
group           mobile type 1
group           fixed type 2
neighbor        {skin} bin
neigh_modify    delay 0 every 1 check yes exclude group fixed fixed
pair_style      granular
pair_coeff      * * hertz/material {E} {e} {nu} tangential mindlin NULL {xt} {mu} damping tsuji
timestep        {dt}
fix             grav mobile gravity {g} vector {gx} {gy} {gz}
fix             integr mobile nve/sphere
fix             frz fixed freeze
velocity        all set 0.0 0.0 0.0
# contact records: the two atom ids, the tangential force on the first (spring + dashpot, capped)
compute         pl all property/local patom1 patom2
compute         pf all pair/local p1 p2 p3
dump            dc all local {chunk} contacts.*.txt c_pl[1] c_pl[2] c_pf[1] c_pf[2] c_pf[3]
dump_modify     dc format float %.17g
dump            da all custom {chunk} atoms.*.txt id type x y z vx vy vz omegax omegay omegaz
dump_modify     da format float %.17g
thermo          {chunk}
"""


def read_dump_rows(path, ncol):
    with open(path) as f:
        lines = f.readlines()
    k = next(i for i, s in enumerate(lines) if s.startswith("ITEM: ATOMS") or s.startswith("ITEM: ENTRIES"))
    rows = [s.split() for s in lines[k + 1:] if s.strip()]
    return np.array(rows, dtype=float).reshape(len(rows), ncol)


def liggghts_beta(e):
    """LIGGGHTS's damping constant of coefficientRestitution e."""
    return math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)


def tsuji_alpha(e):
    """LAMMPS's damping prefactor of `damping tsuji` with restitution parameter e."""
    return (1.2728 - 4.2783 * e + 11.087 * e ** 2 - 22.348 * e ** 3 + 27.467 * e ** 4 - 18.022 * e ** 5
            + 4.8218 * e ** 6)


def tsuji_parameter_for(alpha):
    """The e' in (0, 1] with tsuji_alpha(e') = alpha (the polynomial decreases on [0, 1])."""
    lo, hi = 0.0, 1.0
    if not (tsuji_alpha(hi) <= alpha <= tsuji_alpha(lo)):
        raise RuntimeError("no LAMMPS tsuji parameter gives alpha = %g" % alpha)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if tsuji_alpha(mid) > alpha:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def deck_values(setup, chunk, skin_d):
    g = setup["gravity"]
    gmag = float(np.linalg.norm(g))
    gdir = g / gmag if gmag > 0 else np.array([0.0, 0.0, -1.0])
    return dict(skin=repr(skin_d * setup["diameter"]), E=repr(setup["youngs"]), nu=repr(setup["poisson"]),
                mu=repr(setup["friction"]), dt=repr(setup["dt"]), g=repr(gmag), gx=repr(gdir[0]),
                gy=repr(gdir[1]), gz=repr(gdir[2]), chunk=chunk)


def liggghts_deck(setup, restitution, chunk, skin_d):
    law = run_liggghts.material_and_law(setup["youngs"], setup["poisson"], restitution, setup["friction"])
    return LIGGGHTS_DECK.format(header=run_liggghts.HEADER, material_and_law=law, cols=" ".join("c_pgl[%d]" % k for k in range(1, 17)),
                                cfmt=" ".join(["%.17g"] * 16), afmt=" %.17g" * 9, **deck_values(setup, chunk, skin_d))


def lammps_deck(setup, restitution, chunk, skin_d):
    """The deck, its tsuji prefactor alpha and tangential factor x_t (module docstring)."""
    Es, Gs = statics.moduli(setup)
    alpha = math.sqrt(5.0) * abs(liggghts_beta(restitution))
    xt = math.sqrt(4.0 * Gs / Es)
    deck = LAMMPS_DECK.format(e=repr(tsuji_parameter_for(alpha)), xt=repr(xt), **deck_values(setup, chunk, skin_d))
    return deck, alpha, xt


class PeerProcess:
    """A peer code driven through its standard input: `run` one chunk, then a marker file."""

    atom_columns = 11

    def __init__(self, cmd, workdir, setup, deck, chunk):
        self.workdir, self.chunk, self.step = workdir, chunk, 0
        os.makedirs(workdir, exist_ok=True)
        for name in os.listdir(workdir):
            if name.startswith(("atoms.", "contacts.", "chunk.done")):
                os.remove(os.path.join(workdir, name))
        rows = [(int(i), float(x[0]), float(x[1]), float(x[2]), int(f))
                for i, x, f in zip(setup["ids"], setup["x0"], setup["fixed"])]
        run_liggghts.write_data(os.path.join(workdir, "relax.data"), rows, setup["diameter"], setup["density"],
                                margin=2.0 * setup["diameter"])
        with open(os.path.join(workdir, "in.relax"), "w") as f:
            f.write(deck)
        self.out = open(os.path.join(workdir, "stdout.txt"), "w")
        self.proc = subprocess.Popen(cmd, cwd=workdir, stdin=subprocess.PIPE, stdout=self.out,
                                     stderr=subprocess.STDOUT, universal_newlines=True,
                                     env=dict(os.environ, OMP_NUM_THREADS="1"))
        self.send(deck)

    def send(self, text):
        self.proc.stdin.write(text)
        self.proc.stdin.flush()

    def advance(self, timeout):
        """Run one chunk; return the step reached."""
        done = os.path.join(self.workdir, "chunk.done")
        if os.path.exists(done):
            os.remove(done)
        self.send("run %d post no\nshell touch chunk.done\n" % self.chunk)
        t0 = time.monotonic()
        while not os.path.exists(done):
            if self.proc.poll() is not None:
                raise RuntimeError("the code ended (exit %d); see %s/stdout.txt" % (self.proc.returncode, self.workdir))
            if time.monotonic() - t0 > timeout:
                raise RuntimeError("a chunk took more than %g s" % timeout)
            time.sleep(0.05)
        self.step += self.chunk
        return self.step

    def frame(self, step):
        atoms = read_dump_rows(os.path.join(self.workdir, "atoms.%d.txt" % step), self.atom_columns)
        contacts = read_dump_rows(os.path.join(self.workdir, "contacts.%d.txt" % step), self.contact_columns)
        return atoms, contacts

    def drop(self, step):
        for name in ("atoms.%d.txt" % step, "contacts.%d.txt" % step):
            p = os.path.join(self.workdir, name)
            if os.path.exists(p):
                os.remove(p)

    def close(self):
        try:
            self.send("quit\n")
            self.proc.stdin.close()
            self.proc.wait(timeout=60)
        except (BrokenPipeError, subprocess.TimeoutExpired):
            self.proc.kill()
        self.out.close()


class Liggghts(PeerProcess):
    contact_columns = 16

    def __init__(self, binary, workdir, setup, restitution, chunk, skin_d):
        super().__init__([binary, "-echo", "none", "-log", "log.liggghts"], workdir, setup,
                         liggghts_deck(setup, restitution, chunk, skin_d), chunk)

    @staticmethod
    def frame_state(setup, atoms, contacts):
        """Atoms `id type x y z v w`; contacts `x_i x_j id_i id_j flag F spring xi`."""
        return statics.evaluate(setup, ids=atoms[:, 0].astype(np.int64), x=atoms[:, 2:5], v=atoms[:, 5:8],
                                w=atoms[:, 8:11], a=contacts[:, 6].astype(np.int64),
                                b=contacts[:, 7].astype(np.int64), spring=contacts[:, 12:15])


class Lammps(PeerProcess):
    contact_columns = 5

    def __init__(self, binary, workdir, setup, restitution, chunk, skin_d):
        deck, self.alpha, self.xt = lammps_deck(setup, restitution, chunk, skin_d)
        super().__init__([binary, "-echo", "none", "-log", "log.lammps", "-nocite"], workdir, setup, deck, chunk)

    def frame_state(self, setup, atoms, contacts):
        """Atoms `id type x y z v w`; contacts `id_i id_j F_t`: the spring force is F_t + c_t v_t."""
        ids = atoms[:, 0].astype(np.int64)
        order = np.argsort(ids)
        a, b = contacts[:, 0].astype(np.int64), contacts[:, 1].astype(np.int64)
        ia = order[np.searchsorted(ids[order], a)]
        ib = order[np.searchsorted(ids[order], b)]
        x, v, w = atoms[:, 2:5], atoms[:, 5:8], atoms[:, 8:11]
        R = setup["radius"]
        d = x[ia] - x[ib]
        r = np.linalg.norm(d, axis=1)
        n = d / r[:, None]
        xi = np.maximum(2.0 * R - r, 0.0)
        Es, Gs = statics.moduli(setup)
        Rs = 0.5 * R
        mass = setup["density"] * 4.0 / 3.0 * math.pi * R ** 3
        fixed_by_id = dict(zip(setup["ids"].tolist(), setup["fixed"].tolist()))
        with_fixed = np.array([fixed_by_id[int(p)] or fixed_by_id[int(q)] for p, q in zip(a, b)], dtype=bool)
        meff = np.where(with_fixed, mass, 0.5 * mass)
        knfac = 4.0 / 3.0 * Es * np.sqrt(Rs * xi)
        ct = self.xt * self.alpha * np.sqrt(meff * knfac)
        vr = v[ia] - v[ib]
        vt = vr - np.sum(vr * n, axis=1)[:, None] * n
        wr = R * (w[ia] + w[ib])
        vtr = vt + np.cross(n, wr)
        fs = contacts[:, 2:5] + ct[:, None] * vtr
        kt_eff = 8.0 * Gs * np.sqrt(Rs * xi)
        spring = -fs / np.where(kt_eff > 0, kt_eff, 1.0)[:, None]
        return statics.evaluate(setup, ids=ids, x=x, v=v, w=w, a=a, b=b, spring=spring)
