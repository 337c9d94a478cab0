r"""The paper's values, once: Table 1 (the DEM) and Section 2 (the Monte Carlo's conditions).

Every default of the models and every "paper's value" drawn in a figure comes from here, so a
value of the paper is written in one place. SI units (angles in degrees, as the paper quotes them).

Table 1, parameter values of the DEM simulations (Section 3):

=====================  =========  ======================  ===========================
quantity               symbol     value                   name here
=====================  =========  ======================  ===========================
particle diameter      d          3.0e-3 m                :data:`DIAMETER`
size distribution      --         +-5 %                   :data:`SIZE_SPREAD`
particle density       rho        2500 kg/m^3             :data:`DENSITY`
normal stiffness       k_n        2000 N/m                :data:`K_N`
tangential stiffness   k_t        1000 N/m                :data:`K_T`
normal damping         eta_n      0.22                    :data:`ETA_N`
tangential damping     eta_t      0.2                     :data:`ETA_T`
friction coefficient   mu         0.7                     :data:`MU`
gravity                g          9.81 m/s^2              :data:`G`
inclination            beta       7.5 degree              :data:`BETA`
cylinder radius        R          0.05 m                  :data:`RADIUS`
periodic cell length   L          0.21 m                  :data:`LENGTH`
rotation speed         n          1/12 rev/s              :data:`RPS`
particle number        N_p        15360, 31460            :data:`PARTICLE_NUMBERS` (fill 0.26, 0.5)
time step              dt         1.0e-5 s                :data:`DT`
=====================  =========  ======================  ===========================

Section 3 also gives the roughener lines (:data:`N_ROUGHENERS` = 52 lines of 3 mm spheres), the
step criterion dt <= t_col / :data:`STEPS_PER_COLLISION`, the warm-up of 40 s, 900 s recorded in
15 segments of 60 s, and the DEM bed's angle of repose gamma = 28 degree (:data:`GAMMA`).

Section 2 (Figs. 3-5) runs the Monte Carlo at R, n, gamma = 28 degree and beta = 7.5 degree as
above, with N = 1e5 particles (:data:`MC_PARTICLES`) and, for Fig. 4, the collisional dispersion
constant sigma = 0.055 (:data:`SIGMA`, fitted to the DEM's horizontal drum).
"""

from __future__ import annotations

# ---------------------------------------------------------------- Table 1
DIAMETER = 3.0e-3  #: nominal particle diameter d [m]
SIZE_SPREAD = 0.05  #: half width of the uniform size distribution, relative to d [1] (+-5 %)
DENSITY = 2500.0  #: particle density rho [kg m^-3]
K_N = 2000.0  #: normal spring stiffness per particle k_n [N m^-1]
K_T = 1000.0  #: tangential spring stiffness per particle k_t [N m^-1]
ETA_N = 0.22  #: normal damping factor eta_n [1]
ETA_T = 0.2  #: tangential damping factor eta_t [1]
MU = 0.7  #: coefficient of friction mu [1]
G = 9.81  #: acceleration due to gravity g [m s^-2]
BETA = 7.5  #: inclination of the cylinder axis beta [degree]
RADIUS = 0.05  #: cylinder radius R [m]
LENGTH = 0.21  #: periodic cell length L [m]
RPS = 1.0 / 12.0  #: rotation speed n [rev s^-1]
PARTICLE_NUMBERS = {0.26: 15360, 0.5: 31460}  #: N_p of the paper's runs, by fill [1]
DT = 1.0e-5  #: DEM time step dt [s]

# ---------------------------------------------------------------- Section 3, text
N_ROUGHENERS = 52  #: roughener lines around the wall [1]
ROUGHENER_DIAMETER = 3.0e-3  #: diameter of the roughener spheres [m]
STEPS_PER_COLLISION = 30  #: the step criterion dt <= t_col / 30 [1]
GAMMA = 28.0  #: angle of repose of the DEM bed, also the Monte Carlo's gamma of Figs. 3-5 [degree]
WARMUP = 40.0  #: rotation before the first RMSD segment [s]
RECORD = 900.0  #: simulated time divided into RMSD segments [s]
SEGMENT = 60.0  #: length of one RMSD segment [s]

# ---------------------------------------------------------------- Section 2
SIGMA = 0.055  #: collisional dispersion constant sigma (Fig. 4) [1]
#: the inclination of the horizontal cylinder, on whose DEM sigma is calibrated (Section 2) [degree]
BETA_HORIZONTAL = 0.0
MC_PARTICLES = 100_000  #: particles of the Monte Carlo runs of Figs. 3-5 [1]
