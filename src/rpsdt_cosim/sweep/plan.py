"""A sweep's design points computed one at a time from their index: the case list is never materialised.

A grid's case ``i`` is ``i`` written in the mixed radix of the parameters' value counts (the last
parameter varies fastest).  A Latin hypercube of ``n`` samples gives each dimension ``j`` its own
pseudo-random permutation ``pi_j`` of the ``n`` strata and a jitter ``v_ij`` in [0, 1); sample ``i`` lies
at ``u_ij = (pi_j(i) + v_ij) / n``, so every stratum of every dimension holds exactly one sample, as in
McKay, Beckman and Conover's construction.  The permutation is a keyed Feistel network on the smallest
power-of-four domain that holds ``n``, walked until it lands inside ``[0, n)`` (cycle walking: a
bijection of ``[0, n)``, fewer than four rounds of walking on average).  Keys and jitters are BLAKE2b
of the seed, the dimension and the index, so the plan is the same on every machine.

Memory does not grow with the number of cases: a plan of 10^12 cases holds only its parameters.
"""

from __future__ import annotations

import hashlib
import math
import struct
from collections.abc import Iterator, Sequence
from typing import overload

from rpsdt_cosim.sweep.spec import Parameter, SweepSpec, Value

_ROUNDS = 4
_U64 = struct.Struct("<Q")


def clean(value: float) -> float:
    """12 significant digits, so 0.1 + 2 * 0.1 is written 0.3 in overrides and tables."""
    return float(f"{value:.12g}")


def pick(param: Parameter, u: float) -> Value:
    """The value of ``param`` at the unit-interval coordinate ``u`` of a Latin hypercube point."""
    if param.continuous:
        return clean(param.low + u * (param.high - param.low))
    index = min(int(u * len(param.values)), len(param.values) - 1)  # stratified over the listed values
    return param.values[index]


def _hash64(key: bytes, *words: int) -> int:
    data = b"".join(_U64.pack(w) for w in words)
    return int.from_bytes(hashlib.blake2b(data, digest_size=8, key=key).digest(), "little")


class Permutation:
    """A keyed pseudo-random bijection of ``[0, n)``, evaluated at one index at a time."""

    def __init__(self, n: int, key: bytes) -> None:
        self.n, self._key = n, key
        bits = max(2, (n - 1).bit_length())
        self._half = (bits + 1) // 2  # a Feistel network needs two equal halves: the domain is 4^half
        self._mask = (1 << self._half) - 1

    def _feistel(self, x: int) -> int:
        left, right = x >> self._half, x & self._mask
        for r in range(_ROUNDS):
            left, right = right, left ^ (_hash64(self._key, r, right) & self._mask)
        return (left << self._half) | right

    def __call__(self, i: int) -> int:
        x = self._feistel(i)
        while x >= self.n:  # cycle walking: the orbit of i re-enters [0, n) since the network is a bijection
            x = self._feistel(x)
        return x


class DesignPoints(Sequence[dict[str, Value]]):
    """The parameter values of every case of ``spec``, by index (see module docstring)."""

    def __init__(self, spec: SweepSpec) -> None:
        self.params: tuple[Parameter, ...] = spec.parameters
        self.grid = spec.design == "grid"
        if self.grid:
            self._values = [tuple(clean(v) if isinstance(v, float) else v for v in p.values) for p in self.params]
            self.n_cases: int = math.prod(len(v) for v in self._values)
        else:
            self.n_cases = spec.samples
            seed = _U64.pack(spec.seed)
            self._perms = [Permutation(self.n_cases, hashlib.blake2b(seed + _U64.pack(j), digest_size=16,
                                                                   person=b"rpsdt-lhs-perm").digest())
                           for j in range(len(self.params))]
            self._jitter = [hashlib.blake2b(seed + _U64.pack(j), digest_size=16, person=b"rpsdt-lhs-jit").digest()
                            for j in range(len(self.params))]

    def __len__(self) -> int:
        return self.n_cases  # past sys.maxsize Python's len() refuses: use .n_cases (the CLI's limit comes first)

    def point(self, i: int) -> dict[str, Value]:
        """The values of case ``i`` (0-based)."""
        if not 0 <= i < self.n_cases:
            raise IndexError(f"case index {i} is outside 0..{self.n_cases - 1}")
        out: dict[str, Value] = {}
        if self.grid:
            rest = i
            for p, values in zip(reversed(self.params), reversed(self._values), strict=True):
                rest, digit = divmod(rest, len(values))
                out[p.name] = values[digit]
            return {p.name: out[p.name] for p in self.params}
        n = self.n_cases
        for j, p in enumerate(self.params):
            jitter = (_hash64(self._jitter[j], i) >> 11) * 2.0**-53  # 53 random bits in [0, 1)
            out[p.name] = pick(p, (self._perms[j](i) + jitter) / n)
        return out

    @overload
    def __getitem__(self, i: int) -> dict[str, Value]: ...

    @overload
    def __getitem__(self, i: slice) -> list[dict[str, Value]]: ...

    def __getitem__(self, i: int | slice) -> dict[str, Value] | list[dict[str, Value]]:
        if isinstance(i, slice):
            return [self.point(k) for k in range(*i.indices(self.n_cases))]
        return self.point(i + self.n_cases if i < 0 else i)

    def __iter__(self) -> Iterator[dict[str, Value]]:
        return (self.point(k) for k in range(self.n_cases))
