"""Hamilton quaternions w first (the order of every file the evaluation reads and writes) to and
from SciPy's Rotation, which takes and gives x y z w.

The components are reordered here, explicitly, instead of with Rotation's ``scalar_first``
argument: that appeared in SciPy 1.14, and Debian 12 ships SciPy 1.10. Every conversion between
a w-first quaternion and a Rotation in scripts/ and test/eval/ goes through these two functions.
"""

import numpy as np
from scipy.spatial.transform import Rotation

#: Indices that turn w x y z into x y z w, and back.
_XYZW_FROM_WXYZ = [1, 2, 3, 0]
_WXYZ_FROM_XYZW = [3, 0, 1, 2]


def rotation_from_wxyz(q_wxyz) -> Rotation:
    """The rotation of the quaternion(s) @p q_wxyz, shape (4,) or (N, 4), w first.

    Like Rotation.from_quat, the quaternions need not be unit: they are normalized.
    """
    q = np.asarray(q_wxyz, dtype=float)
    if q.shape[-1] != 4 or q.ndim > 2:
        raise ValueError(f"expected quaternions of shape (4,) or (N, 4), got {q.shape}")
    return Rotation.from_quat(q[..., _XYZW_FROM_WXYZ])


def wxyz_from_rotation(rot: Rotation) -> np.ndarray:
    """The unit quaternion(s) of @p rot, w first: shape (4,) for one rotation, (N, 4) for N.

    The sign is the one Rotation.as_quat gives (q and -q are the same rotation).
    """
    return np.asarray(rot.as_quat())[..., _WXYZ_FROM_XYZW]
