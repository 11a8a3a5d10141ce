"""The seed's fits to the lab's bead drops (Guettler et al. 2009, eq. 12, 13; 3D, SI units), against which the
`penetration` diagnostic and its plots compare a run."""
from __future__ import annotations

import numpy as np


def eq12_depth_m(mass_kg, v0_m_s):
    """Seed eq. 12 (3D lab fit): D = 3.86e-2 m^0.23 v0^0.89 (m, kg, m/s)."""
    return 3.86e-2 * np.asarray(mass_kg) ** 0.23 * np.asarray(v0_m_s) ** 0.89


def eq13_time_s(mass_kg, v0_m_s):
    """Seed eq. 13 (3D lab fit): T = 6.77e-2 m^0.23 v0^0.01 (s, kg, m/s)."""
    return 6.77e-2 * np.asarray(mass_kg) ** 0.23 * np.asarray(v0_m_s) ** 0.01
