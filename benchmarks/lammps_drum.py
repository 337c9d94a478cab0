r"""LAMMPS reference for the DEM throughput benchmark (issue 4, "Performance").

Builds the paper's drum (Section 3, Table 1) in LAMMPS, settles a bed in it with the
wall turning, then times ``--steps`` steps of the rotating bed and prints, as its last
line::

    particle-steps/s: <value>

= flowing grains x timed steps / wall seconds of the timed ``run`` alone (LAMMPS's own
"Loop time" of that run: input parsing, bed building and settling are excluded; the
52 x L/3 mm roughener spheres are not counted as particles).
``benchmarks/dem_throughput.py`` prints the same figure for rotdisp's engine.

Requirements
------------
LAMMPS is an optional benchmark dependency, not a dependency of rotdisp. The script
needs a LAMMPS binary with the GRANULAR package (``pair_style granular``,
``fix wall/gran/region``); Debian's package has it::

    apt-get install lammps          # /usr/bin/lmp, LAMMPS 29 Sep 2021 on bookworm

``--np N > 1`` runs ``mpirun -np N lmp`` (Debian's lammps pulls in Open MPI). Only the
Python standard library is used.

Usage::

    python benchmarks/lammps_drum.py --fill 0.26 --length 0.042 --steps 40000 --np 1
    python benchmarks/lammps_drum.py --check-contact   # verify the contact mapping

The drum (cylinder frame of rotdisp's DEM: z along the axis, periodic, positive downhill)
-----------------------------------------------------------------------------------------
R = 0.05 m, periodic cell length L along z (a multiple of the 3 mm roughener pitch),
axis inclined at beta = 7.5 deg: gravity g (0, -cos beta, +sin beta), g = 9.81 m/s^2.
The wall rotates about +z at Omega = 2 pi n, n = 1/12 rev/s: a smooth cylinder
(``fix wall/gran/region`` on a ``region cylinder ... rotate``, whose velocity enters the
contact) plus 52 lines of 3 mm spheres with centres on the wall at angles
2 pi k / 52 at t = 0, moved rigidly by ``fix move rotate`` (their spin included) and
excluded from time integration (``fix freeze``; they are not in the integrated group).
Grains: N = round(15360 L / 0.21 m) at fill 0.26, round(31460 L / 0.21 m) at fill 0.5
(Table 1 scaled with L), diameters uniform in 3 mm x [0.95, 1.05], density 2500 kg/m^3,
``fix nve/sphere`` with dt = 1e-5 s; neighbour skin 0.5 mm, rebuilt when needed
(``neigh_modify delay 0 every 1 check yes``; roughener-roughener pairs excluded).
The bed is built inside LAMMPS: a random subset of an insertion lattice inside the drum
(no overlaps), falling and settling with the wall already turning, in chunks of 0.05 s,
until the kinetic energy per grain is below KE_SETTLED_FACTOR x 1/2 m (Omega R)^2
and at least --settle-min of simulated time has passed (default 2 s: at fill 0.26 the
fallen bed is at rest in the turning drum by 0.2 s, first avalanches at about 1.1 s,
steady avalanching from about 1.8 s); the timed run continues from that state.

Contact law: Table 1 and Eqs. 16-17 mapped onto ``pair_style granular``
------------------------------------------------------------------------
Paper, for a pair with 1/m_ij = 1/m_i + 1/m_j and 1/k_ij = 1/k_i + 1/k_j::

    (16)  F_n = max(0, k_n,ij delta_n - 2 eta_n sqrt(m_ij k_n,ij) v_n)
    (17)  F_t = min(mu k_n,ij delta_n, |k_t,ij delta_t - 2 eta_t sqrt(m_ij k_n,ij) v_t|)

LAMMPS (``hooke k_n e tangential linear_history k_t x_t mu damping tsuji limit_damping``)
takes the pair stiffness directly, so k_n = 2000 N/m per particle in series gives
k_n = 1000 N/m and k_t = 500 N/m. Its normal damping force is
alpha(e) sqrt(m_eff k_n) v_n with Tsuji's polynomial alpha(e) of the coefficient e it
reads; we pass e = alpha^-1(2 eta_n) (root found here by bisection, alpha is monotonic on
[0, 1]), so the damping is 2 eta_n sqrt(m_ij k_n) with the exact per-pair effective mass:
Eq. 16's damping reproduced to rounding. ``limit_damping`` gives Eq. 16's max(0, ...).
Tangential damping in LAMMPS is x_t times the normal damping prefactor; x_t =
eta_t / eta_n gives 2 eta_t sqrt(m_ij k_n) v_t, Eq. 17's damping exactly.
``--check-contact`` verifies this on the binary: head-on pair and wall collisions against
the closed-form restitution of Eq. 16 (with its max(0, ...)).

Where LAMMPS differs from the paper (inexact, documented):

* Coulomb cap: LAMMPS caps |F_t| at mu |F_n| with the total normal force (elastic plus
  damping, clamped at 0), Eq. 17 at mu k_n delta_n (elastic part only). While sliding
  LAMMPS resets the spring so that spring + damping equals the cap (the paper does not
  say how the history is treated).
* Integrator: velocity Verlet (``fix nve/sphere``), not third-order Adams-Bashforth.
* Contact kinematics: relative spin enters as r_i omega_i + r_j omega_j and torques act
  at r_i - delta_n/2; the tangential history is rotated into the tangent plane with its
  magnitude kept.
* Rougheners and wall have infinite mass: m_eff = m_grain (``fix freeze`` tells pair
  granular so; ``fix wall/gran`` uses the grain's mass).

The paper leaves the wall open; the defaults treat wall and rougheners as spheres of the
grains' material: the same pair values (k_n 1000 N/m, k_t 500 N/m, eta_n, eta_t, mu) with
m_eff = m_grain. rotdisp's engine must make the same choice for a like-for-like timing.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TEMPLATE = Path(__file__).resolve().parent / "lammps" / "in.drum"

# ---- Table 1 ----
D_NOMINAL = 3.0e-3  # nominal grain diameter [m]
SIZE_SPREAD = 0.05  # uniform +-5 % on the diameter [1]
RHO = 2500.0  # grain density [kg m^-3]
K_N_PARTICLE = 2000.0  # normal stiffness per particle [N m^-1]
K_T_PARTICLE = 1000.0  # tangential stiffness per particle [N m^-1]
ETA_N = 0.22  # normal damping factor [1]
ETA_T = 0.2  # tangential damping factor [1]
MU = 0.7  # friction coefficient [1]
G = 9.81  # gravity [m s^-2]
BETA_DEG = 7.5  # axis inclination [degree]
RADIUS = 0.05  # cylinder radius [m]
RPS = 1.0 / 12.0  # rotation speed [rev s^-1]
DT = 1.0e-5  # timestep [s]
L_PAPER = 0.21  # periodic cell length of Table 1 [m]
N_AT_L_PAPER = {0.26: 15360, 0.5: 31460}  # grains at L_PAPER for each fill (Table 1)

# ---- Section 3: wall rougheners ----
N_ROUGHENERS = 52  # lines of spheres around the circumference
D_ROUGHENER = 3.0e-3  # their diameter and axial pitch [m]

# ---- numerical choices of this benchmark ----
SKIN = 0.5e-3  # neighbour skin [m]: 1/6 d, grains move < 0.1 mm per 100 steps
LATTICE_GAP = 0.25e-3  # insertion lattice spacing = largest diameter + gap [m]
WALL_GAP = 0.1e-3  # insertion cylinder keeps this clear of the rougheners [m]
SETTLE_CHUNK_S = 0.05  # settling runs in chunks of this simulated time [s]
# settled: KE per grain below this multiple of 1/2 m (Omega R)^2, the kinetic energy of a
# grain riding on the wall. A rolling bed keeps a few times that (flowing layer) while the
# falling bed starts ~1e3 times above it.
KE_SETTLED_FACTOR = 10.0
THERMO_STEPS = 5000  # thermo output interval [steps]
TSUJI_TOL = 1e-15  # bisection tolerance on Tsuji's coefficient [1]

LENGTH_RANGE = (0.003, 1.0)  # accepted --length [m]
STEPS_RANGE = (1, 10**9)
NP_RANGE = (1, 256)
SEED_RANGE = (1, 900_000_000)  # LAMMPS seeds: positive ints


# ------------------------------------------------------------------ model figures
def pair_stiffness(k_i: float, k_j: float) -> float:
    """Series stiffness 1/k_ij = 1/k_i + 1/k_j [N/m] (paper, after Eqs. 16-17)."""
    return 1.0 / (1.0 / k_i + 1.0 / k_j)


def tsuji_alpha(e: float) -> float:
    """LAMMPS's ``damping tsuji`` prefactor alpha(e) (pair_granular.cpp, Tsuji et al. 1992).

    The normal damping force is alpha(e) sqrt(m_eff k_n) v_n for Hooke contacts.
    """
    return 1.2728 - 4.2783 * e + 11.087 * e**2 - 22.348 * e**3 + 27.467 * e**4 - 18.022 * e**5 + 4.8218 * e**6


def tsuji_coefficient(eta: float) -> float:
    """Coefficient e for ``damping tsuji`` such that alpha(e) = 2 eta (Eq. 16's damping).

    alpha decreases monotonically from alpha(0) = 1.2728 to alpha(1) = 3e-4 on [0, 1].
    """
    target = 2.0 * eta
    lo, hi = 0.0, 1.0
    if not tsuji_alpha(hi) < target < tsuji_alpha(lo):
        raise ValueError(
            f"eta = {eta!r}: 2 eta must lie in ({tsuji_alpha(hi):.4g}, "
            f"{tsuji_alpha(lo):.4g}) to map onto LAMMPS's damping tsuji"
        )
    while hi - lo > TSUJI_TOL:
        mid = 0.5 * (lo + hi)
        if tsuji_alpha(mid) > target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def grain_mass(d: float = D_NOMINAL) -> float:
    """Mass of a grain of diameter d [kg]."""
    return RHO * math.pi / 6.0 * d**3


def restitution_eq16(eta: float) -> float:
    """Normal restitution of Eq. 16 (linear spring-dashpot, no attraction) [1].

    m x'' = -(k x + c x'), c = 2 eta sqrt(m k), x(0) = 0, x'(0) = v0. With
    omega_d = omega_0 sqrt(1 - eta^2) and theta = omega_d t,
    x = (v0/omega_d) e^(-eta omega_0 t) sin theta; max(0, ...) ends the contact where
    k x + c x' = 0, i.e. tan theta* = -2 eta sqrt(1-eta^2) / (1 - 2 eta^2), theta* in
    (pi/2, pi) (eta < 1/sqrt 2). Then e = |x'(t*)| / v0
    = exp(-eta theta*/sqrt(1-eta^2)) |cos theta* - eta/sqrt(1-eta^2) sin theta*|.
    """
    if not 0.0 < eta < 1.0 / math.sqrt(2.0):
        raise ValueError(f"eta = {eta!r}: allowed range (0, 1/sqrt(2))")
    s = math.sqrt(1.0 - eta**2)
    theta = math.pi - math.atan(2.0 * eta * s / (1.0 - 2.0 * eta**2))
    return math.exp(-eta * theta / s) * abs(math.cos(theta) - eta / s * math.sin(theta))


def n_grains(fill: float, length: float) -> int:
    """Grains for the fill at cell length L: Table 1's number scaled with L / 0.21 m."""
    return round(N_AT_L_PAPER[fill] * length / L_PAPER)


def roughener_positions(length: float) -> list[tuple[float, float, float]]:
    """Centres of the roughener spheres at t = 0 [m]: 52 lines on r = R, pitch 3 mm."""
    n_line = round(length / D_ROUGHENER)
    out = []
    for k in range(N_ROUGHENERS):
        phi = 2.0 * math.pi * k / N_ROUGHENERS
        for j in range(n_line):
            out.append((RADIUS * math.cos(phi), RADIUS * math.sin(phi), (j + 0.5) * D_ROUGHENER))
    return out


def insertion_lattice(length: float) -> tuple[float, float, float, int]:
    """Insertion lattice (spacing across, along the axis [m]), its cylinder radius [m]
    and its number of sites (as LAMMPS's create_atoms counts them: sites at
    (i + 1/2) a inside the cylinder)."""
    d_max = D_NOMINAL * (1.0 + SIZE_SPREAD)
    ax = d_max + LATTICE_GAP
    nz = max(1, int(length // ax))
    az = length / nz
    rins = RADIUS - 0.5 * D_ROUGHENER - 0.5 * d_max - WALL_GAP
    m = int(rins / ax) + 1
    per_layer = sum(
        1
        for i in range(-m - 1, m + 1)
        for j in range(-m - 1, m + 1)
        if ((i + 0.5) * ax) ** 2 + ((j + 0.5) * ax) ** 2 <= rins**2
    )
    return ax, az, rins, per_layer * nz


# ------------------------------------------------------------------ LAMMPS plumbing
def find_lmp(path: str | None) -> str:
    """Path of the LAMMPS binary; SystemExit with advice when there is none."""
    if path is not None:
        found = shutil.which(path)
        if found is None:
            sys.exit(f"error: --lmp {path!r}: no such executable")
        return found
    for name in ("lmp", "lmp_serial", "lmp_mpi"):
        found = shutil.which(name)
        if found:
            return found
    sys.exit(
        "error: no LAMMPS binary (lmp) on PATH. This benchmark needs LAMMPS with "
        "the GRANULAR package: install Debian's package (apt-get install lammps) "
        "or pass --lmp PATH."
    )


def check_lmp(lmp: str) -> str:
    """Version line of the binary; SystemExit unless it has the styles the drum uses."""
    try:
        res = subprocess.run([lmp, "-h"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        sys.exit(f"error: cannot run {lmp} -h: {exc}")
    text = res.stdout
    sections = {m.group(1).lower(): m.end() for m in re.finditer(r"^\* (\w+) styles:?[ \t]*$", text, flags=re.M)}

    def styles(kind: str) -> set[str]:
        start = sections.get(kind)
        if start is None:
            return set()
        end = text.find("\n* ", start)
        return set(text[start : end if end > 0 else None].split())

    missing = []
    if "granular" not in styles("pair"):
        missing.append("pair_style granular")
    for fix in ("wall/gran/region", "move", "freeze", "nve/sphere", "gravity"):
        if fix not in styles("fix"):
            missing.append(f"fix {fix}")
    if missing:
        sys.exit(f"error: {lmp} lacks {', '.join(missing)} (needs the GRANULAR package, as in Debian's lammps)")
    version = next((ln.strip() for ln in text.splitlines() if "Simulator" in ln), "")
    return version.replace("Large-scale Atomic/Molecular Massively Parallel Simulator - ", "LAMMPS ")


def launcher(n_ranks: int) -> list[str]:
    """Command prefix for n_ranks MPI ranks ([] for a serial run)."""
    if n_ranks == 1:
        return []
    mpirun = shutil.which("mpirun") or shutil.which("mpiexec")
    if mpirun is None:
        sys.exit(f"error: --np {n_ranks} needs mpirun on PATH (Debian: openmpi-bin)")
    return [mpirun, "-np", str(n_ranks)]


def run_lammps(cmd: list[str], workdir: Path, log: Path) -> str:
    """Run LAMMPS in workdir, return its log; SystemExit with the log's tail on failure."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1")
    with open(log.with_suffix(".screen"), "w") as screen:
        res = subprocess.run(cmd, cwd=workdir, stdout=screen, stderr=subprocess.STDOUT, env=env)
    text = log.read_text() if log.exists() else ""
    if res.returncode != 0:
        tail = "\n".join((text or log.with_suffix(".screen").read_text()).splitlines()[-25:])
        sys.exit(f"error: LAMMPS exited with status {res.returncode}; end of its log ({log}):\n{tail}")
    return text


def lammps_vars(values: dict[str, object]) -> list[str]:
    """-var NAME VALUE arguments; floats in full precision."""
    out = []
    for name, value in values.items():
        out += ["-var", name, repr(value) if isinstance(value, float) else str(value)]
    return out


LOOP_RE = re.compile(
    r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps "
    r"with (\d+) atoms",
    re.M,
)


def write_roughener_data(path: Path, length: float) -> int:
    """LAMMPS data file: box, 2 atom types, the roughener spheres (type 2)."""
    pos = roughener_positions(length)
    half = RADIUS + D_ROUGHENER
    lines = [
        "rotdisp LAMMPS drum: wall rougheners (benchmarks/lammps_drum.py)",
        "",
        f"{len(pos)} atoms",
        "2 atom types",
        "",
        f"{-half!r} {half!r} xlo xhi",
        f"{-half!r} {half!r} ylo yhi",
        f"0.0 {length!r} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    for i, (x, y, z) in enumerate(pos, start=1):
        lines.append(f"{i} 2 {D_ROUGHENER!r} {RHO!r} {x!r} {y!r} {z!r}")
    path.write_text("\n".join(lines) + "\n")
    return len(pos)


# ------------------------------------------------------------------ benchmark
def drum_variables(args: argparse.Namespace, rough_data: str) -> dict[str, object]:
    """Every value the template in.drum reads."""
    beta = math.radians(BETA_DEG)
    ax, az, rins, _ = insertion_lattice(args.length)
    kn = pair_stiffness(K_N_PARTICLE, K_N_PARTICLE)
    kt = pair_stiffness(K_T_PARTICLE, K_T_PARTICLE)
    e_tsuji = tsuji_coefficient(ETA_N)
    omega = 2.0 * math.pi * RPS
    ke_thr = KE_SETTLED_FACTOR * 0.5 * grain_mass() * (omega * RADIUS) ** 2
    chunk = round(SETTLE_CHUNK_S / DT)
    return {
        "rough_data": rough_data,
        "R": RADIUS,
        "L": args.length,
        "ngrain": n_grains(args.fill, args.length),
        "d": D_NOMINAL,
        "spread": SIZE_SPREAD,
        "rho": RHO,
        "ax": ax,
        "az": az,
        "rins": rins,
        "seed": args.seed,
        "kn": kn,
        "edamp": e_tsuji,
        "kt": kt,
        "xgt": ETA_T / ETA_N,
        "mu": MU,
        # wall: same material as the grains (see module docstring)
        "knw": kn,
        "edampw": e_tsuji,
        "ktw": kt,
        "xgtw": ETA_T / ETA_N,
        "muw": MU,
        "g": G,
        "gx": 0.0,
        "gy": -math.cos(beta),
        "gz": math.sin(beta),
        "rps": RPS,
        "dt": DT,
        "skin": SKIN,
        "settle_chunk": chunk,
        "settle_min": max(1, math.ceil(args.settle_min / SETTLE_CHUNK_S)),
        "settle_max": max(1, math.ceil(args.settle_max / SETTLE_CHUNK_S)),
        "ke_thr": ke_thr,
        "steps": args.steps,
        "thermo": THERMO_STEPS,
    }


def benchmark(args: argparse.Namespace) -> int:
    lmp = find_lmp(args.lmp)
    version = check_lmp(lmp)
    prefix = launcher(args.np)
    n = n_grains(args.fill, args.length)
    _, _, _, sites = insertion_lattice(args.length)
    if n > sites:
        sys.exit(
            f"error: {n} grains do not fit the insertion lattice ({sites} sites) "
            f"for --fill {args.fill} --length {args.length}"
        )
    workdir = Path(args.workdir) if args.workdir else Path(tempfile.mkdtemp(prefix="lmpdrum"))
    workdir.mkdir(parents=True, exist_ok=True)
    n_rough = write_roughener_data(workdir / "rougheners.data", args.length)
    log = workdir / "log.lammps"
    values = drum_variables(args, "rougheners.data")
    cmd = (
        prefix
        + [lmp, "-nocite", "-echo", "none", "-screen", "none", "-log", str(log), "-in", str(TEMPLATE)]
        + lammps_vars(values)
    )
    print(f"{version} ({lmp}), {args.np} MPI rank(s), {os.cpu_count()} cores here")
    print(
        f"drum: R={RADIUS} m, L={args.length} m, beta={BETA_DEG} deg, n={RPS:.4f} rev/s, "
        f"fill {args.fill}: {n} grains + {n_rough} roughener spheres; work dir {workdir}"
    )
    t0 = time.perf_counter()
    text = run_lammps(cmd, workdir, log)
    wall_total = time.perf_counter() - t0
    settled = re.search(r"^SETTLED time (\S+) ke_per_grain (\S+)", text, re.M)
    done = re.search(r"^TIMED_DONE grains (\d+) ke_per_grain (\S+)", text, re.M)
    loops = LOOP_RE.findall(text)
    if not (settled and done and loops):
        sys.exit(f"error: LAMMPS log {log} lacks the settled/timed markers")
    loop_s, procs, steps, atoms = loops[-1]
    loop_s, steps = float(loop_s), int(steps)
    grains = int(done.group(1))
    if steps != args.steps or grains != n or int(atoms) != n + n_rough:
        sys.exit(
            f"error: timed run has {steps} steps, {grains} grains, {atoms} atoms; "
            f"expected {args.steps}, {n}, {n + n_rough}"
        )
    settle_wall = sum(float(t) for t, *_ in loops[:-1])
    print(
        f"settled after {float(settled.group(1)):.2f} s simulated (KE per grain "
        f"{float(settled.group(2)):.3g} J, threshold {values['ke_thr']:.3g} J) in "
        f"{settle_wall:.1f} s wall"
    )
    print(
        f"timed run: {steps} steps of {grains} grains on {procs} procs in {loop_s:.2f} s "
        f"(LAMMPS loop time; KE per grain at the end {float(done.group(2)):.3g} J); "
        f"whole LAMMPS job {wall_total:.1f} s"
    )
    if not args.workdir:
        shutil.rmtree(workdir, ignore_errors=True)
    print(f"particle-steps/s: {grains * steps / loop_s:.4g}")
    return 0


# ------------------------------------------------------------------ contact check
CONTACT_INPUT = """\
units si
atom_style sphere
atom_modify map array
boundary f f f
comm_modify vel yes
region box block -0.06 0.06 -0.06 0.06 -0.01 0.01 units box
create_box 1 box
pair_style granular
pair_coeff * * hooke ${kn} ${edamp} tangential linear_history ${kt} ${xgt} ${mu} damping tsuji limit_damping
neighbor ${skin} bin
neigh_modify delay 0 every 1 check yes
timestep ${dt}
fix nve all nve/sphere
if "${case} == 1" then &
  "create_atoms 1 single -0.00151 0 0 units box" &
  "create_atoms 1 single 0.00151 0 0 units box" &
  "set type 1 diameter ${d}" "set type 1 density ${rho}" &
  "set atom 1 vx ${v0}" "set atom 2 vx -${v0}" &
  "variable vout equal -vx[1]" &
else &
  "create_atoms 1 single 0 $(-v_R+0.5*v_d+1e-5) 0 units box" &
  "set type 1 diameter ${d}" "set type 1 density ${rho}" "set atom 1 vy -${v0}" &
  "region drum cylinder z 0 0 ${R} INF INF side in units box" &
  "fix wall all wall/gran/region granular hooke ${kn} ${edamp} tangential linear_history ${kt} ${xgt} ${mu} damping tsuji limit_damping region drum" &
  "variable vout equal vy[1]"
run ${nsteps}
print "VOUT $(v_vout:%.17g)"
"""  # noqa: E501 (a LAMMPS command in quotes cannot be split across lines)


def check_contact(args: argparse.Namespace) -> int:
    """Head-on pair and wall collisions in LAMMPS against Eq. 16's restitution."""
    lmp = find_lmp(args.lmp)
    version = check_lmp(lmp)
    v0 = 0.1
    e_exact = restitution_eq16(ETA_N)
    kn = pair_stiffness(K_N_PARTICLE, K_N_PARTICLE)
    print(f"{version} ({lmp}); Eq. 16 restitution for eta_n = {ETA_N}: {e_exact:.6f}")
    ok = True
    with tempfile.TemporaryDirectory(prefix="lmpcontact") as tmp:
        path = Path(tmp) / "in.contact"
        path.write_text(CONTACT_INPUT)
        # dt = 1e-7 s resolves the contact (t_col / dt > 4000): tests the mapping, to
        # 1e-3; dt = 1e-5 s is the benchmark's step (velocity Verlet), shown for scale.
        for case, name, m_eff in ((1, "pair", grain_mass() / 2), (2, "wall", grain_mass())):
            t_col = math.pi / math.sqrt(kn / m_eff * (1.0 - ETA_N**2))
            for dt, tol in ((1e-7, 1e-3), (DT, None)):
                values = {
                    "kn": kn,
                    "edamp": tsuji_coefficient(ETA_N),
                    "kt": pair_stiffness(K_T_PARTICLE, K_T_PARTICLE),
                    "xgt": ETA_T / ETA_N,
                    "mu": MU,
                    "skin": SKIN,
                    "dt": dt,
                    "case": case,
                    "d": D_NOMINAL,
                    "rho": RHO,
                    "v0": v0,
                    "R": RADIUS,
                    "nsteps": round(3.0 * t_col / dt),
                }
                log = Path(tmp) / f"log.{case}.{dt:g}"
                text = run_lammps(
                    [lmp, "-nocite", "-echo", "none", "-screen", "none", "-log", str(log), "-in", str(path)]
                    + lammps_vars(values),
                    Path(tmp),
                    log,
                )
                e = float(re.search(r"^VOUT (\S+)", text, re.M).group(1)) / v0
                rel = e / e_exact - 1.0
                verdict = ""
                if tol is not None:
                    good = abs(rel) < tol
                    ok &= good
                    verdict = f"  {'ok' if good else 'FAIL'} (|rel| < {tol:g})"
                print(
                    f"{name}: dt = {dt:g} s (t_col/dt = {t_col / dt:.0f}): e = {e:.6f}, "
                    f"rel. deviation {rel:+.2e}{verdict}"
                )
    print("contact mapping " + ("verified" if ok else "NOT verified"))
    return 0 if ok else 1


# ------------------------------------------------------------------ command line
def _bounded(kind, lo, hi, name, unit=""):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not a {kind.__name__}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{name} = {value!r}{unit} outside the allowed range [{lo}, {hi}]{unit}")
        return value

    return parse


def bounded(p: argparse.ArgumentParser, flag: str, kind, bounds, default, help: str, unit: str = "") -> None:
    """Add the option ``flag`` of type ``kind`` within ``bounds`` (lo, hi), its errors naming it."""
    p.add_argument(flag, type=_bounded(kind, *bounds, flag.lstrip("-"), unit), default=default, help=help)


def _length(text: str) -> float:
    value = _bounded(float, *LENGTH_RANGE, "length", " m")(text)
    pitch = value / D_ROUGHENER
    if abs(pitch - round(pitch)) > 1e-9:
        raise argparse.ArgumentTypeError(
            f"length = {value!r} m is not a multiple of the roughener pitch "
            f"{D_ROUGHENER} m (allowed: 0.003, 0.006, ... up to {LENGTH_RANGE[1]} m)"
        )
    return value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--fill",
        type=float,
        default=0.26,
        choices=sorted(N_AT_L_PAPER),
        help="fill fraction of the cross-section [1]; sets the grain number "
        "(Table 1: 15360 or 31460 at L = 0.21 m, scaled with L)",
    )
    p.add_argument(
        "--length",
        type=_length,
        default=0.042,
        help="periodic cell length L [m], a multiple of 0.003 m (default 0.042)",
    )
    bounded(p, "--steps", int, STEPS_RANGE, 40000, "timesteps of the timed run [1] (dt = 1e-5 s; default 40000)")
    bounded(p, "--np", int, NP_RANGE, 1, "MPI ranks [1]; > 1 runs mpirun -np N (default 1)")
    p.add_argument("--lmp", default=None, help="LAMMPS binary [path]; default: lmp on PATH (Debian's lammps)")
    bounded(p, "--seed", int, SEED_RANGE, 20240607, "random seed for insertion sites and diameters [1]")
    settle = "settle at least this simulated time [s] (default 2.0: the bed avalanches steadily from about 1.8 s"
    bounded(p, "--settle-min", float, (0.0, 100.0), 2.0, settle + " of wall rotation)", " s")
    bounded(
        p, "--settle-max", float, (0.05, 100.0), 5.0, "give up settling after this simulated time [s] (default 5)", " s"
    )
    p.add_argument(
        "--workdir",
        default=None,
        help="keep LAMMPS input data and logs in this directory [path] (default: a temporary directory, removed)",
    )
    p.add_argument(
        "--check-contact",
        action="store_true",
        help="instead of the benchmark, verify the Eq. 16 damping mapping with "
        "head-on pair and wall collisions in LAMMPS",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.check_contact:
        return check_contact(args)
    if args.settle_min > args.settle_max:
        build_parser().error(f"settle-min = {args.settle_min} s exceeds settle-max = {args.settle_max} s")
    return benchmark(args)


if __name__ == "__main__":
    sys.exit(main())
