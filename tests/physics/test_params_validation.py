"""The Python API's parameter objects check every bound themselves, with the one-line message the experiment
loader passes on (the loader relies on them, not on a copy): each bound rejected just beyond it and
accepted on it, named with its owner, field and unit."""

import re

import pytest

import bistiff as b

LINK = {"mass": 1.0, "length": 0.3, "inertia": 0.01}
BSA = {"stiffness": (100.0,), "spring_inertia": (1e-3,)}

# (constructor, base keyword arguments, field, rejected value, message, accepted boundary value or None)
BOUNDS = [
    (b.LinkParams, LINK, "mass", 0.0, "link.mass = 0: must be > 0 kg", None),
    (b.LinkParams, LINK, "mass", 1.0001e4, "link.mass = 10001: must be <= 10000 kg", 1e4),
    (b.LinkParams, LINK, "length", 0.0, "link.length = 0: must be > 0 m", None),
    (b.LinkParams, LINK, "length", 100.5, "link.length = 100.5: must be <= 100 m", 100.0),
    (b.LinkParams, LINK, "inertia", -1e-9, "link.inertia = -1e-09: must be >= 0 kg m^2", 0.0),
    (b.LinkParams, LINK, "inertia", 1.0001e4, "link.inertia = 10001: must be <= 10000 kg m^2", 1e4),
    (b.LinkParams, LINK, "com", -0.01, "link.com = -0.01: must be >= 0 m", 0.0),
    (b.LinkParams, LINK, "com", 0.31, "link.com = 0.31: must be <= 0.3 m", 0.3),
    (b.ChainParams, {"links": (b.LinkParams(**LINK),)}, "gravity", -0.1, "gravity = -0.1: must be >= 0 m/s^2", 0.0),
    (b.ChainParams, {"links": (b.LinkParams(**LINK),)}, "gravity", 100.5, "gravity = 100.5: must be <= 100 m/s^2",
     100.0),
    (b.BsaParams, BSA, "stiffness", (0.0,), "bsa.stiffness[0] = 0: must be > 0 Nm/rad", None),
    (b.BsaParams, BSA, "stiffness", (1.5e7,), "bsa.stiffness[0] = 1.5e+07: must be <= 1e+07 Nm/rad", (1e7,)),
    (b.BsaParams, BSA, "spring_inertia", (0.0,), "bsa.spring_inertia[0] = 0: must be > 0 kg m^2", None),
    (b.BsaParams, BSA, "spring_inertia", (1001.0,), "bsa.spring_inertia[0] = 1001: must be <= 1000 kg m^2",
     (1000.0,)),
    (b.BsaParams, BSA, "motor_velocity_max", 0.0, "bsa.motor_velocity_max = 0: must be > 0 rad/s", None),
    (b.BsaParams, BSA, "motor_velocity_max", 1.5e4, "bsa.motor_velocity_max = 15000: must be <= 10000 rad/s", 1e4),
    (b.VsaParams, {}, "stiffness_min", -1.0, "vsa.stiffness_min = -1: must be >= 0 Nm/rad", 0.0),
    (b.VsaParams, {}, "stiffness_max", 0.0, "vsa.stiffness_max = 0: must be > 0 Nm/rad", None),
    (b.VsaParams, {}, "stiffness_rate_max", 0.0, "vsa.stiffness_rate_max = 0: must be > 0 Nm/(rad s)", None),
    (b.VsaParams, {}, "motor_velocity_max", 0.0, "vsa.motor_velocity_max = 0: must be > 0 rad/s", None),
    (b.ClutchParams, {}, "torque_max", 0.0, "clutch.torque_max = 0: must be > 0 Nm", None),
    (b.ClutchParams, {}, "t_separate", -0.001, "clutch.t_separate = -0.001: must be >= 0 s", 0.0),
    (b.ClutchParams, {}, "t_connect", -0.001, "clutch.t_connect = -0.001: must be >= 0 s", 0.0),
    (b.ClutchParams, {}, "engage", "later", "clutch.engage = 'later': must be one of with_release, after_release",
     "after_release"),
    (b.SeaParams, {"stiffness": (100.0,)}, "stiffness", (0.0,), "sea.stiffness[0] = 0: must be > 0 Nm/rad", None),
    (b.SeaParams, {"stiffness": (100.0,)}, "stiffness", (10000000.5,),
     "sea.stiffness[0] = 1e+07: must be <= 1e+07 Nm/rad", (1e7,)),
    (b.RigidParams, {}, "motor_velocity_max", 0.0, "rigid.motor_velocity_max = 0: must be > 0 rad/s", None),
]


@pytest.mark.parametrize("make, base, field, bad, message, ok", BOUNDS,
                         ids=[f"{c[0].__name__}.{c[2]}={c[3]}" for c in BOUNDS])
def test_each_bound_is_checked_with_its_message(make, base, field, bad, message, ok):
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        make(**{**base, field: bad})
    if ok is not None:
        assert getattr(make(**{**base, field: ok}), field) == ok


def test_values_that_are_not_numbers():
    with pytest.raises(ValueError, match=r"^link.mass = 'heavy': must be a number$"):
        b.LinkParams(**{**LINK, "mass": "heavy"})
    with pytest.raises(ValueError, match=r"^link.length = True: must be a number$"):
        b.LinkParams(**{**LINK, "length": True})
    with pytest.raises(ValueError, match=r"^clutch.torque_max = inf: must be finite$"):
        b.ClutchParams(torque_max=float("inf"))


def test_the_chain_names_its_links_and_its_limits():
    """Messages of a link in a chain name its place (links[i]); a chain has 1..MAX_LINKS links; a link whose
    inertia and centre of mass are both zero would make M(q) singular."""
    with pytest.raises(ValueError, match=r"^links\[1\].mass = 0: must be > 0 kg$"):
        b.ChainParams(links=(b.LinkParams(**LINK), b.LinkParams(**{**LINK, "label": "links[1]", "mass": 0.0})))
    chain = b.ChainParams(links=(b.LinkParams(**LINK), b.LinkParams(**LINK)))
    assert [link.label for link in chain.links] == ["links[0]", "links[1]"]
    assert chain.n == 2
    with pytest.raises(ValueError, match=r"^links = \[\]: a chain needs at least one link$"):
        b.ChainParams(links=())
    b.ChainParams(links=(b.LinkParams(**LINK),) * b.params.MAX_LINKS)
    with pytest.raises(ValueError, match=rf"^links: {b.params.MAX_LINKS + 1} links; bistiff models chains of at most "
                                         rf"{b.params.MAX_LINKS} \(the model"):
        b.ChainParams(links=(b.LinkParams(**LINK),) * (b.params.MAX_LINKS + 1))
    with pytest.raises(ValueError, match=r"^link.inertia = 0 with com = 0: the joint would carry no inertia"):
        b.LinkParams(mass=1.0, length=0.3, inertia=0.0, com=0.0)
    assert b.LinkParams(mass=1.0, length=0.3, inertia=0.0, com=0.1).com_distance == 0.1  # a point mass off the axis
    assert b.LinkParams(mass=1.0, length=0.3, inertia=0.0).com_distance == 0.15  # mid-link by default


def test_vsa_stiffness_range_is_ordered():
    with pytest.raises(ValueError, match=r"^vsa.stiffness_max = 40: must be > 50 Nm/rad$"):
        b.VsaParams(stiffness_min=50.0, stiffness_max=40.0)
    assert b.VsaParams(stiffness_min=0.0).stiffness_min == 0.0


def test_messages_without_a_unit_and_the_singular_link():
    """A bound without a unit ends at the number (no stray space); a link with neither inertia nor an offset
    centre of mass is refused with the reason."""
    from bistiff.params import check_number

    with pytest.raises(ValueError, match=r"^solver.tol = -1: must be > 0$"):
        check_number("solver", "tol", -1.0, low=0.0)
    with pytest.raises(ValueError, match=r"^tol = -1: must be > 0$"):
        check_number("", "tol", -1.0, low=0.0)
    with pytest.raises(ValueError) as info:
        b.LinkParams(mass=1.0, length=0.3, inertia=0.0, com=0.0)
    assert str(info.value) == ("link.inertia = 0 with com = 0: the joint would carry no inertia (M(q) singular); "
                               "give inertia > 0 or com > 0")


def test_per_joint_values_are_tuples_of_floats():
    p = b.BsaParams(stiffness=[100, 120], spring_inertia=[1, 2])
    assert p.stiffness == (100.0, 120.0) and p.spring_inertia == (1.0, 2.0)
    assert all(isinstance(v, float) for v in (*p.stiffness, *p.spring_inertia))
    with pytest.raises(ValueError, match=r"^bsa.spring_inertia = 0.001: must be a tuple, one value per joint$"):
        b.BsaParams(stiffness=(100.0,), spring_inertia=0.001)
    with pytest.raises(ValueError, match=r"^bsa.stiffness\[0\] = 1e\+07: must be <= 1e\+07 Nm/rad$"):
        b.BsaParams(stiffness=(10000000.5,), spring_inertia=(1e-3,))  # just above the bound
