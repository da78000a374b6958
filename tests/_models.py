"""Model files written for the tests (TOML text)."""

__all__ = ["AGEING_FRICTION", "AGEING_LAW", "AGEING_TEMPLATE", "LZH_FRICTION", "MEMORY", "lzh_like"]

#: an LZH-like law with a second state: a velocity memory w that strengthens friction by c w
MEMORY = """
name = "lzh-memory"
state = ["z", "w"]
[parameters]
nu = { unit = "kg/s", value = 90.0, gt = 0.0 }
eta = { unit = "s", value = 0.1, gt = 0.0 }
R = { unit = "m", value = 8e-06, gt = 0.0 }
z_m = { unit = "m", value = 8e-06, gt = 0.0 }
beta = { unit = "N", value = 0.021599999999999998, min = 0.0 }
F_d = { unit = "N", value = 0.0, min = 0.0 }
c = { unit = "kg/s", value = 5.0, min = 0.0 }
tau = { unit = "s", value = 0.05, gt = 0.0 }
[equations]
friction = "F_d - beta*(z - z_m)/R - nu*v*(z - z_m)/R + c*w"
z = "-z/eta - v*(z - z_m)/R"
w = "(v - w)/tau"
[ranges]
z = ["0", "z_m"]
[presets.dry]
m = 0.01
k = 135.0
V = 0.00011
"""


#: the ageing law's file with its friction and evolution left to fill (``.format(name=..., friction=...,
#: theta=...)``): the tests of hostile expressions edit one equation at a time
AGEING_TEMPLATE = '''
name = "{name}"
state = ["theta"]

[parameters]
sigma = {{ unit = "N", value = 1.0, gt = 0.0 }}
a = {{ unit = "1", value = 0.01, gt = 0.0 }}
b = {{ unit = "1", value = 0.015, min = 0.0 }}
Dc = {{ unit = "m", value = 1e-5, gt = 0.0 }}
V0 = {{ unit = "m/s", value = 1e-6, gt = 0.0 }}
mu0 = {{ unit = "1", value = 0.6 }}

[equations]
friction = "{friction}"
theta = "{theta}"

[presets.lab]
m = 0.01
k = 1000.0
V = 1e-6
'''
AGEING_FRICTION = "sigma*(mu0 + a*log(v/V0) + b*log(V0*theta/Dc))"
AGEING_LAW = "1 - v*theta/Dc"


#: Eq. (2), the friction of the paper's model, in a model file's text
LZH_FRICTION = "F_d - beta*(z - z_m)/R - nu*v*(z - z_m)/R"

_LZH_LIKE = """
name = "{name}"
state = ["z"]
[parameters]
nu = {{ unit = "kg/s", value = 90.0, gt = 0.0 }}
eta = {{ unit = "s", value = 0.1, gt = 0.0 }}
R = {{ unit = "m", value = 8e-06, gt = 0.0 }}
z_m = {{ unit = "m", value = 8e-06, gt = 0.0 }}
beta = {{ unit = "N", value = 0.0216, min = 0.0 }}
F_d = {{ unit = "N", value = 0.0, min = 0.0 }}
{extra}
[equations]
friction = "{friction}"
z = "{z}"
{ranges}
[presets.dry]
m = 0.01
k = 135.0
V = 0.00011
"""


def lzh_like(name: str, z: str, friction: str = LZH_FRICTION, extra: str = "", ranged: bool = True) -> str:
    """A model file of the paper's parameters (the ``dry`` preset) with the dilatancy law ``z`` and the
    friction ``friction``; ``extra``: more parameter lines; ``ranged``: declare 0 <= z <= z_m."""
    return _LZH_LIKE.format(name=name, z=z, friction=friction, extra=extra,
                            ranges='[ranges]\nz = ["0", "z_m"]' if ranged else "")
