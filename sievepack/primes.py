"""LIGGGHTS wants random seeds that are primes above 10000; derive them reproducibly from one user seed."""


def _is_prime(n: int) -> bool:
    if n < 2:
        return False
    if n % 2 == 0:
        return n == 2
    f = 3
    while f * f <= n:
        if n % f == 0:
            return False
        f += 2
    return True


def prime_seeds(seed: int, count: int) -> list[int]:
    """``count`` distinct primes > 10000 determined by ``seed`` (same seed, same primes)."""
    out, n = [], 10007 + (abs(int(seed)) * 7919) % 9_000_000
    while len(out) < count:
        if _is_prime(n):
            out.append(n)
        n += 1
    return out
