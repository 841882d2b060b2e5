"""vins_eval.quat: w-first quaternions to and from SciPy's Rotation, on rotations whose matrix is
known in closed form; and no evaluation file asks SciPy for w first itself (``scalar_first`` needs
SciPy 1.14, Debian 12 ships 1.10)."""

import math
import os
import re
import unittest

import numpy as np
import scipy
from scipy.spatial.transform import Rotation

from evaltest_util import REPO_ROOT, SCRIPTS_DIR
from vins_eval.quat import rotation_from_wxyz, wxyz_from_rotation

# 90 degrees about z: x -> y, y -> -x.
Q_Z90_WXYZ = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]
R_Z90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
# 180 degrees about x.
Q_X180_WXYZ = [0.0, 1.0, 0.0, 0.0]
R_X180 = np.diag([1.0, -1.0, -1.0])


def same_rotation(q_a, q_b):
    """Unit quaternions q and -q are the same rotation."""
    q_a, q_b = np.asarray(q_a), np.asarray(q_b)
    return min(np.max(np.abs(q_a - q_b)), np.max(np.abs(q_a + q_b))) < 1e-12


class QuatTest(unittest.TestCase):
    def test_one_quaternion_to_matrix(self):
        np.testing.assert_allclose(rotation_from_wxyz(Q_Z90_WXYZ).as_matrix(), R_Z90, atol=1e-15)
        np.testing.assert_allclose(rotation_from_wxyz(Q_X180_WXYZ).as_matrix(), R_X180, atol=1e-15)

    def test_matrix_to_quaternion(self):
        q = wxyz_from_rotation(Rotation.from_matrix(R_Z90))
        self.assertEqual(q.shape, (4,))
        self.assertTrue(same_rotation(q, Q_Z90_WXYZ), q)
        q = wxyz_from_rotation(Rotation.from_matrix(R_X180))
        self.assertTrue(same_rotation(q, Q_X180_WXYZ), q)

    def test_stacks_and_round_trip(self):
        rng = np.random.default_rng(11)
        q = rng.normal(size=(50, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        rot = rotation_from_wxyz(q)
        self.assertEqual(len(rot), 50)
        back = wxyz_from_rotation(rot)
        self.assertEqual(back.shape, (50, 4))
        for a, b in zip(q, back):
            self.assertTrue(same_rotation(a, b), (a, b))
        # Row by row the same as one quaternion at a time, and w first: the scalar is cos(angle/2).
        angles = rot.magnitude()
        np.testing.assert_allclose(np.abs(back[:, 0]), np.cos(angles / 2), atol=1e-12)
        np.testing.assert_allclose(rotation_from_wxyz(q[7]).as_matrix(), rot[7].as_matrix(),
                                   atol=1e-15)

    def test_not_unit_is_normalized(self):
        rot = rotation_from_wxyz(3.0 * np.array(Q_Z90_WXYZ))
        np.testing.assert_allclose(rot.as_matrix(), R_Z90, atol=1e-15)

    def test_wrong_shape(self):
        with self.assertRaises(ValueError):
            rotation_from_wxyz([1.0, 0.0, 0.0])
        with self.assertRaises(ValueError):
            rotation_from_wxyz(np.zeros((2, 2, 4)))

    def test_agrees_with_scalar_first_where_scipy_has_it(self):
        major, minor = (int(v) for v in scipy.__version__.split(".")[:2])
        if (major, minor) < (1, 14):
            self.skipTest(f"SciPy {scipy.__version__} has no scalar_first (1.14 and later)")
        rng = np.random.default_rng(12)
        q = rng.normal(size=(20, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        np.testing.assert_allclose(rotation_from_wxyz(q).as_matrix(),
                                   Rotation.from_quat(q, scalar_first=True).as_matrix(), atol=1e-15)
        rot = Rotation.from_rotvec(rng.normal(size=(20, 3)))
        np.testing.assert_array_equal(wxyz_from_rotation(rot), rot.as_quat(scalar_first=True))

    def test_no_file_uses_scalar_first(self):
        """The evaluation must run on Debian 12's SciPy 1.10: vins_eval.quat reorders instead."""
        here = os.path.dirname(os.path.abspath(__file__))
        files = [os.path.join(here, f) for f in os.listdir(here)]
        files += [os.path.join(SCRIPTS_DIR, f) for f in os.listdir(SCRIPTS_DIR)]
        eval_dir = os.path.join(SCRIPTS_DIR, "vins_eval")
        files += [os.path.join(eval_dir, f) for f in os.listdir(eval_dir)]
        pattern = re.compile(r"scalar_first\s*=")
        offenders = []
        for path in files:
            if not path.endswith(".py") or os.path.samefile(path, __file__):
                continue
            with open(path, encoding="utf-8") as f:
                for lineno, line in enumerate(f, 1):
                    if pattern.search(line):
                        offenders.append(f"{os.path.relpath(path, REPO_ROOT)}:{lineno}")
        self.assertEqual(offenders, [])


if __name__ == "__main__":
    unittest.main()
