"""The planar lander's equations of motion derived symbolically from its 3D kinematics (sympy).

An independent derivation of what ``planar_kernel`` writes out by hand (docs/planar_model.md
§3-4): the three-legged lander is built with ``sympy.physics.mechanics`` as a chassis and three
legs in 3D, each leg a rigid body turned from the body frame about its own hinge axis, legs 2 and 3
at +-120 deg about the lander's axis; the symmetric motions are then imposed (legs 2 and 3 share
one deflection, nothing moves out of the plane) and Lagrange's equations give the mass matrix,
the velocity-product terms and gravity of the 5 coordinates (x, y, psi, varphi_1, varphi_23).
The feet's positions come out in 3D, so their Jacobians carry the out-of-plane motion of feet 2
and 3. ``lambdified()`` turns all of it into numpy functions for the test that checks the hand
derivation (``tests/test_planar_derivation.py``).

Needs sympy (a test dependency); nothing in the simulation imports this module.
"""

from __future__ import annotations

from functools import lru_cache

__all__ = ["SYMBOLS", "derive", "lambdified"]

#: Parameter symbols, in the order the lambdified functions take them.
SYMBOLS = ("m_c", "m_l", "a", "s", "r_h", "h", "I_c", "I_Q", "I_ax", "g", "theta_0")


@lru_cache(maxsize=1)
def derive():
    """Symbolic (q, u, M, h, G, feet, feet_jacobians) of the planar lander.

    ``q`` = (x, y, psi, varphi_1, varphi_23) as functions of time, ``u`` their rates, ``M`` the
    5x5 mass matrix, ``h`` the velocity-product terms (Lagrange's equations read
    ``M q'' + h = G + Q``), ``G`` the generalised gravity force, ``feet`` the 3D positions of the
    three feet (x horizontal in the plane, y up, z out of it) and their Jacobians d(foot)/dq.
    """
    import sympy as sp  # noqa: PLC0415 (a test dependency, imported on use)
    from sympy.physics import mechanics as me  # noqa: PLC0415

    t = sp.Symbol("t")
    m_c, m_l, a, s, r_h, h, i_c, i_q, i_ax, g, th0 = sp.symbols(" ".join(SYMBOLS), real=True)
    x, y, psi, ph1, ph2 = (sp.Function(n)(t) for n in ("x", "y", "psi", "varphi1", "varphi23"))
    q = [x, y, psi, ph1, ph2]
    u = [sp.diff(qi, t) for qi in q]

    world = me.ReferenceFrame("N")  # N.x horizontal in the plane, N.y up, N.z out of the plane
    body = world.orientnew("B", "Axis", [psi, world.z])  # B.x radial to leg 1, B.y the axis
    origin = me.Point("origin")
    origin.set_vel(world, 0)
    hub = origin.locatenew("O", x * world.x + y * world.y)  # centre of the hinge circle
    hub.set_vel(world, sp.diff(x, t) * world.x + sp.diff(y, t) * world.y)

    chassis_com = hub.locatenew("C", h * body.y)
    chassis_com.v2pt_theory(hub, world, body)
    chassis = me.RigidBody("chassis", chassis_com, body, m_c,
                           (me.inertia(body, i_c, i_c, i_c), chassis_com))
    bodies = [chassis]
    feet = []
    for k, (azimuth, deflection) in enumerate(((0, ph1), (2 * sp.pi / 3, ph2),
                                               (-2 * sp.pi / 3, ph2))):
        # the leg's radial direction turned about the body's axis, then the leg about its hinge
        radial = body.orientnew(f"R{k}", "Axis", [-azimuth, body.y])
        leg = radial.orientnew(f"L{k}", "Axis", [th0 + deflection, radial.z])
        hinge = hub.locatenew(f"H{k}", r_h * radial.x)
        hinge.v2pt_theory(hub, world, radial)
        com = hinge.locatenew(f"Q{k}", a * leg.x)
        com.v2pt_theory(hinge, world, leg)
        foot = hinge.locatenew(f"P{k}", s * leg.x)
        bodies.append(me.RigidBody(f"leg{k}", com, leg, m_l,
                                   (me.inertia(leg, i_ax, i_q, i_q), com)))
        feet.append(foot)

    kinetic = sum(b.kinetic_energy(world) for b in bodies)
    potential = g * sum(b.mass * b.masscenter.pos_from(origin).dot(world.y) for b in bodies)
    kinetic = sp.expand(sp.simplify(kinetic))
    mass = sp.Matrix(5, 5, lambda i, j: sp.diff(kinetic, u[i], u[j]))
    qdd = [sp.diff(ui, t) for ui in u]
    lagrange = [sp.diff(sp.diff(kinetic, u[i]), t) - sp.diff(kinetic, q[i]) for i in range(5)]
    bias = sp.Matrix([sp.expand(lagrange[i] - sum(mass[i, j] * qdd[j] for j in range(5)))
                      for i in range(5)])
    gravity = sp.Matrix([-sp.diff(potential, qi) for qi in q])
    positions = [sp.Matrix([f.pos_from(origin).dot(world.x), f.pos_from(origin).dot(world.y),
                            f.pos_from(origin).dot(world.z)]) for f in feet]
    jacobians = [p.jacobian(q) for p in positions]
    return q, u, mass, bias, gravity, positions, jacobians


@lru_cache(maxsize=1)
def lambdified():
    """numpy functions of (q[5], u[5], params[len(SYMBOLS)]): mass matrix (5, 5), h (5,),
    gravity (5,), feet positions (3, 3) and feet Jacobians (3, 3, 5)."""
    import sympy as sp  # noqa: PLC0415

    q, u, mass, bias, gravity, positions, jacobians = derive()
    qs = sp.symbols("q0:5", real=True)
    us = sp.symbols("u0:5", real=True)
    params = sp.symbols(" ".join(SYMBOLS), real=True)
    t = sp.Symbol("t")
    subs = {}
    for qi, ui, qsym, usym in zip(q, u, qs, us, strict=True):
        subs[ui] = usym
        subs[qi] = qsym
    # rates first (they contain the functions), then the functions themselves
    def plain(expr):
        expr = expr.subs({ui: subs[ui] for ui in u})
        return expr.subs({qi: subs[qi] for qi in q})

    args = (qs, us, params)
    del t
    return (
        sp.lambdify(args, plain(mass), "numpy"),
        sp.lambdify(args, plain(bias), "numpy"),
        sp.lambdify(args, plain(gravity), "numpy"),
        sp.lambdify(args, sp.Matrix([plain(p).T for p in positions]), "numpy"),
        [sp.lambdify(args, plain(jac), "numpy") for jac in jacobians],
    )
