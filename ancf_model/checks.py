"""Checks of parameter combinations and of resources, before a model is built: what each parameter's own
range cannot catch (the FMUs run them at the end of initialization; a script may call them too).

Each check raises ``ValueError`` naming the parameters, their values and the valid range, or returns the
text of a warning (None when there is nothing to say).
"""
import math
import os

#: The slenderness L / r (r = sqrt(I / A), the radius of gyration of the section) of a beam this element
#: models. Below 10 the beam is no slender beam: shear deformation and the rotary inertia of the section,
#: which the Euler-Bernoulli element neglects (Eq. 1-15 use the centre line and its slope only), change its
#: bending by several per cent and more (Timoshenko). Above 1e5 the element's axial stiffness exceeds its
#: bending stiffness by the factor (L / r)^2 > 1e10, and the iteration matrix keeps fewer than six of the 16
#: significant digits of a double for the bending response (the Newton iteration then fails or returns the
#: bending of a rounding error). The paper's links lie in between (the slider-crank's crank 61, rod 122; the
#: spin-up beams 447 and 755).
SLENDERNESS = (10.0, 1e5)

#: What a model needs per coordinate at its peak (n = coordinates plus multipliers), bounded from above:
#: every array of the integrator is linear in n (the iteration matrix, its factors, the stiffness, damping,
#: constraint-Hessian and load-jump matrices as bands of at most 2 kl + ku + 1 columns, the vectors, the
#: model's F and I, the native state and its scratch), and so are the builder's Python objects. The bound holds for the
#: beams of the mechanisms here (the band grows with the modes per element).
BYTES_PER_COORDINATE = 64 * 1024


def beam_coordinates(elements: int, modes: int) -> int:
    """The coordinates of one beam (body.FlexibleBeam): 4 per node, 2 per mode and element."""
    return 4 * (elements + 1) + 2 * modes * elements


def check_beam_section(body: str, length: float, area: float, second_moment: float):
    """ValueError unless the section makes a slender beam of ``length`` (SLENDERNESS)."""
    r = math.sqrt(second_moment / area)
    slenderness = length / r
    lo, hi = SLENDERNESS
    if not lo <= slenderness <= hi:
        raise ValueError(
            f"the {body} is no beam this element models: length {length:g} m with area {area:g} m2 and second "
            f"moment {second_moment:g} m4 (radius of gyration sqrt(I/A) = {r:.4g} m) gives a slenderness "
            f"L / r = {slenderness:.4g}, outside [{lo:g}, {hi:g}]; change the length, the area or the second "
            f"moment")


def crank_revolution_warning(crank_length: float, rod_length: float):
    """The warning when a slider-crank cannot turn a full crank revolution (the crank is not shorter than the
    rod: at crank angle 90 degrees the rod cannot reach the slide), else None."""
    if crank_length < rod_length:
        return None
    return (f"crank_length = {crank_length:g} m is not shorter than rod_length = {rod_length:g} m: the slider-crank "
            f"cannot turn a full crank revolution (at a crank angle of {math.degrees(math.asin(rod_length / crank_length)):.4g} "
            f"degrees the rod cannot reach the slide); the linkage jams there and the rod bends")


def available_memory() -> int:
    """Bytes this machine can give a new allocation: MemAvailable of /proc/meminfo (Linux), else the physical
    memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def memory_estimate(coordinates: int) -> int:
    """Bytes a model with ``coordinates`` coordinates needs at its peak (BYTES_PER_COORDINATE each)."""
    return BYTES_PER_COORDINATE * coordinates


def check_memory(coordinates: int, what: str, limit: int = None):
    """ValueError when the model's estimated memory exceeds ``limit`` (default: available_memory())."""
    limit = available_memory() if limit is None else limit
    need = memory_estimate(coordinates)
    if need > limit:
        raise ValueError(f"{what} gives {coordinates} coordinates; the model would need about "
                         f"{need / 2**30:.3g} GiB ({BYTES_PER_COORDINATE // 1024} KiB per coordinate), more than "
                         f"the {limit / 2**30:.3g} GiB this machine has available; use fewer elements or modes")
