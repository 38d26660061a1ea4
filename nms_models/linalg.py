"""The two dense matrix routines the models need, on numpy alone.

The FMUs' runtime imports no scipy: importing scipy.linalg made up most of an FMU's first
instantiate in a host (docs/importing.md). Both routines follow the published algorithms that
scipy's own versions implement, and the tests compare them with scipy's.
"""
from __future__ import annotations

import numpy as np

# Higham (2005), "The scaling and squaring method for the matrix exponential revisited":
# largest 1-norm for which the [m/m] Pade approximant is accurate to double precision
_THETA = {3: 1.495585217958292e-2, 5: 2.539398330063230e-1, 7: 9.504178996162932e-1,
          9: 2.097847961257068e0, 13: 5.371920351148152e0}
_PADE = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0,
        3960.0, 90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
         129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
         40840800.0, 960960.0, 16380.0, 182.0, 1.0),
}


def expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Pade approximant (Higham 2005), of the
    balanced matrix: the inverse internal models' step matrices have 1-norms near 1e9 that an
    exact power-of-two similarity brings to about 4, so that few squarings (and no loss of
    accuracy) follow, as with the norm estimates of scipy's Al-Mohy & Higham (2009) method."""
    A = np.asarray(A, dtype=float)
    if A.shape[0] == 0:
        return np.zeros((0, 0))
    d = balance_scaling(A)
    return _expm(A / d[:, None] * d[None, :]) * d[:, None] / d[None, :]


def _expm(A):
    n = A.shape[0]
    I = np.eye(n)
    norm = np.linalg.norm(A, 1)
    for m in (3, 5, 7, 9):
        if norm <= _THETA[m]:
            return _pade(A, I, m)
    s = max(0, int(np.ceil(np.log2(norm / _THETA[13])))) if norm > 0 else 0
    E = _pade(A / 2.0 ** s, I, 13)
    for _ in range(s):
        E = E @ E
    return E


def _pade(A, I, m):
    b = _PADE[m]
    A2 = A @ A
    if m < 13:
        powers = [I, A2]
        for _ in range(2, m // 2 + 1):
            powers.append(powers[-1] @ A2)
        U = A @ sum(b[2 * j + 1] * P for j, P in enumerate(powers))
        V = sum(b[2 * j] * P for j, P in enumerate(powers))
    else:
        A4 = A2 @ A2
        A6 = A4 @ A2
        U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I)
        V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I
    return np.linalg.solve(V - U, V + U)


def balance_scaling(A: np.ndarray) -> np.ndarray:
    """Diagonal scaling D (powers of two, returned as a vector) that balances the row and column
    norms of D^-1 A D: LAPACK's xGEBAL with job 'S' (no permutation), as scipy.linalg.matrix_balance."""
    A = np.array(A, dtype=float)
    n = A.shape[0]
    scale = np.ones(n)
    tiny = np.finfo(float).tiny / np.finfo(float).eps
    sfmin1, sfmax1 = tiny, 1.0 / tiny
    sfmin2, sfmax2 = 2.0 * sfmin1, 1.0 / (2.0 * sfmin1)
    converged = False
    while not converged:
        converged = True
        for i in range(n):
            c, r = np.linalg.norm(A[:, i]), np.linalg.norm(A[i, :])
            ca, ra = np.max(np.abs(A[:, i])), np.max(np.abs(A[i, :]))
            if c == 0.0 or r == 0.0:
                continue
            g, f, s = r / 2.0, 1.0, c + r
            while c < g and max(f, c, ca) < sfmax2 and min(r, g, ra) > sfmin2:
                f, c, ca, r, g, ra = 2 * f, 2 * c, 2 * ca, r / 2, g / 2, ra / 2
            g = c / 2.0
            while g >= r and max(r, ra) < sfmax2 and min(f, c, g, ca) > sfmin2:
                f, c, g, ca, r, ra = f / 2, c / 2, g / 2, ca / 2, 2 * r, 2 * ra
            if c + r >= 0.95 * s:
                continue
            if f < 1.0 and scale[i] < 1.0 and f * scale[i] <= sfmin1:
                continue
            if f > 1.0 and scale[i] > 1.0 and scale[i] >= sfmax1 / f:
                continue
            scale[i] *= f
            A[i, :] /= f
            A[:, i] *= f
            converged = False
    return scale
