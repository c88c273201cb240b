"""Type aliases of the public API: one pose vs a batch of poses, and the shapes of the results.

The pose-batched methods are overloaded on the kind of pose argument:

* ``Pose``, one pose (3,): a sequence of three numbers (``[x, y, z]``, a tuple) or a ``Point``
  (the named points ``m.Q2``, ``m.point(name)``) -> the single result (a float, an ``Array1``...);
* ``PoseBatch``, a batch (N, 3): a sequence of triples or a ``PoseGrid`` (``m.workspace_grid()``)
  -> the batched result, with a leading N axis;
* ``Poses``, anything else numpy converts, in particular an ndarray whose shape the type checker
  does not know -> the union of the two (narrow it with ``isinstance``, or state what the array is
  with ``Point(a)`` / ``PoseGrid(a)``, which return ``a`` itself).

``Point`` and ``PoseGrid`` are ``typing.NewType`` s of the 1-D and 2-D float64 array types: an
array of unknown shape is not one of them, so it never silently takes the single-pose (or the
batch) overload. The length 3 is checked at run time (ValueError), not by the type checker.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NewType, TypeAlias

import numpy as np
import numpy.typing as npt

#: float64 arrays of 1, 2 and 3 axes (numpy's ndarray carries the number of axes), and of any.
Array1: TypeAlias = np.ndarray[tuple[int], np.dtype[np.float64]]
Array2: TypeAlias = np.ndarray[tuple[int, int], np.dtype[np.float64]]
Array3: TypeAlias = np.ndarray[tuple[int, int, int], np.dtype[np.float64]]
Array: TypeAlias = npt.NDArray[np.float64]
#: A bool array (N,), one per pose of a batch.
BoolArray1: TypeAlias = np.ndarray[tuple[int], np.dtype[np.bool_]]

#: An array (3,) known to be one pose, mm (``Point(a)`` returns a unchanged).
Point = NewType("Point", Array1)
#: An array (N, 3) known to be a batch of poses, mm (``PoseGrid(a)`` returns a unchanged).
PoseGrid = NewType("PoseGrid", Array2)

#: One pose (3,), mm.
Pose: TypeAlias = Sequence[float] | Point
#: A seed: an int in [0, 2**64), a numpy Generator (one draw), a SeedSequence or None (fresh
#: entropy, recorded in the result); see ``pkmsens._validate.seed``.
SeedLike: TypeAlias = int | np.random.Generator | np.random.SeedSequence | None
#: A batch of poses (N, 3), mm.
PoseBatch: TypeAlias = Sequence[Sequence[float]] | PoseGrid
#: One pose or a batch, when the type checker cannot tell which (anything numpy converts).
Poses: TypeAlias = npt.ArrayLike
