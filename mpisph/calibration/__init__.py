"""Calibration runs of the porous dust model against the seed's lab data (issue 3).

`compression`: isotropic and uniaxial-strain compression of a box under an imposed affine velocity field,
compared with Sigma(phi) of seed eq. 10 and the Table 1 fits (eq. 9). `tension`: a bar pulled apart at its
ends, failure stress against the tensile strength T(phi) of seed eq. 8. `plots`: CSV and PNG output.
Command line: `python -m mpisph.calibration KIND JOB.toml --out DIR` (see `mpisph.calibration.__main__`).
"""
