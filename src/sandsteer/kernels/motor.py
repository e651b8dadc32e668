"""Drive energy of one wheel: the DC gear-motor model and the mechanical power (SPEC §6).

Scalar functions, floats in and floats out, SI units; :func:`drive_powers` sums them over the
four wheels for the rover step (kernels.rover), and :func:`supply_powers` and
:func:`mechanical_powers` map them over arrays for the layers above (``rover.motor``), so the
formula exists once. :class:`MotorParams` is the named record of one motor's numbers.

Sign convention. Wheel torque tau [N m] and wheel speed omega [rad/s] are signed about the
same axis (+y_w, positive spin rolls forward, SPEC §1); tau is the torque the motor applies to
the wheel. Motor torque, motor speed and motor current take the sign of the wheel quantity
they come from, so the motor turns in the wheel's sense (a gearbox that reverses the direction
changes nothing but a sign that cancels in every power). Every power is then invariant under
(tau, omega) -> (-tau, -omega): a wheel driven backward costs what it costs forward.

The motor is *driving* when tau omega >= 0: it delivers power to the wheel, or holds a torque
at standstill (stall, omega = 0: copper loss only). It is *back-driven* when tau and omega have
opposite signs: the wheel pushes the motor, which brakes it.
"""

from collections import namedtuple

import numpy as np

from .jit import jit, jit_inline

#: One drive motor (all four wheels use the same) and the rover's base load, SPEC §6, SI units:
#: gear ratio G [-], gearbox efficiency eta_g [-], torque constant k_t [N m/A], winding
#: resistance R_w [ohm], no-load current I_0 [A], driver efficiency eta_d [-], base load
#: P_base [W] (counted once per rover). Built by ``MotorSpec.kernel_params()``.
MotorParams = namedtuple(
    "MotorParams",
    ("gear_ratio", "gearbox_efficiency", "torque_constant_Nm_per_A", "winding_resistance_ohm",
     "no_load_current_A", "driver_efficiency", "base_load_W"),
)


@jit_inline
def motor_supply_power(
    wheel_torque_Nm,
    wheel_speed_rad_s,
    gear_ratio,
    gearbox_efficiency,
    torque_constant_Nm_per_A,
    winding_resistance_ohm,
    no_load_current_A,
    driver_efficiency,
):
    """Power one motor draws from the supply [W] and its current [A], SPEC §6.

    With G the gear ratio, eta_g the gearbox efficiency, k_t the torque constant, R_w the
    winding resistance, I_0 the no-load current and eta_d the driver efficiency:

        tau_m = tau / (G eta_g)   when driving (tau omega >= 0; the gearbox loses on the way out)
        tau_m = tau eta_g / G     when back-driven (the gearbox loses on the way in)
        omega_m = G omega
        I_m = tau_m / k_t + I_0 sign(omega_m)
        P_m = I_m^2 R_w + k_t omega_m I_m,  clipped at 0 (the supply takes nothing back)
        P   = P_m / eta_d

    The no-load current always flows in the sense of rotation: the motor's own friction
    opposes its motion whichever way power flows, so when back-driven the wheel first pays
    for that friction (the current falls from I_0 towards 0) and only beyond it does the motor
    generate (I_m against omega_m, P_m < 0, clipped to 0). While driving, tau_m and I_0 sign(omega_m)
    have the sign of omega_m, so P_m >= tau omega / eta_g >= 0 needs no clipping. A strongly
    back-driven motor turning slowly can cost power again (|I_m R_w| above the back-EMF: the
    driver must reverse the voltage to hold the prescribed speed, "plugging"); the formula keeps
    that. At omega = 0 (stall) sign(omega_m) = 0: a held torque costs copper loss only.

    Returns (supply power of this motor P >= 0 [W], motor current I_m [A], signed in the
    wheel's sense: that of omega_m while driving, of tau at stall). The base load P_base is the caller's (it belongs to the rover, not the motor).
    """
    # classify by signs rather than by the product: tau * omega can underflow to -0.0
    back_driven = (wheel_torque_Nm > 0.0 and wheel_speed_rad_s < 0.0) or (
        wheel_torque_Nm < 0.0 and wheel_speed_rad_s > 0.0
    )
    if back_driven:
        motor_torque_Nm = wheel_torque_Nm * gearbox_efficiency / gear_ratio
    else:
        motor_torque_Nm = wheel_torque_Nm / (gear_ratio * gearbox_efficiency)
    motor_speed_rad_s = gear_ratio * wheel_speed_rad_s
    direction = 0.0
    if motor_speed_rad_s > 0.0:
        direction = 1.0
    elif motor_speed_rad_s < 0.0:
        direction = -1.0
    current_A = motor_torque_Nm / torque_constant_Nm_per_A + no_load_current_A * direction
    power_W = (
        current_A * current_A * winding_resistance_ohm
        + torque_constant_Nm_per_A * motor_speed_rad_s * current_A
    )
    if power_W < 0.0:
        power_W = 0.0
    return power_W / driver_efficiency, current_A


@jit_inline
def mechanical_power(torque_Nm, speed_rad_s):
    """Mechanical power a motor delivers to its wheel [W], SPEC §6: max(tau omega, 0).

    No regeneration: a back-driven wheel (tau omega < 0) costs 0 and gives nothing back.
    """
    power_W = torque_Nm * speed_rad_s
    if power_W < 0.0:
        return 0.0
    return power_W


@jit_inline
def drive_powers(drive_torque_Nm, wheel_speed_rad_s, motor, current_A):
    """Mechanical power sum_i max(tau_i omega_i, 0) [W] and supply power sum_i P_i + P_base [W]
    of the four drive motors (SPEC §6), from the drive torques (4,) [N m] and wheel speeds
    (4,) [rad/s]; writes the motor currents current_A (4,) [A]. ``motor`` is a
    :class:`MotorParams`."""
    p_mech = 0.0
    p_elec = motor.base_load_W
    for i in range(4):
        p_mech += mechanical_power(drive_torque_Nm[i], wheel_speed_rad_s[i])
        p_supply, current_A[i] = motor_supply_power(
            drive_torque_Nm[i], wheel_speed_rad_s[i], motor.gear_ratio, motor.gearbox_efficiency,
            motor.torque_constant_Nm_per_A, motor.winding_resistance_ohm, motor.no_load_current_A,
            motor.driver_efficiency)
        p_elec += p_supply
    return p_mech, p_elec


@jit
def supply_powers(wheel_torque_Nm, wheel_speed_rad_s, gear_ratio, gearbox_efficiency, torque_constant_Nm_per_A,
                  winding_resistance_ohm, no_load_current_A, driver_efficiency):
    """(n,) :func:`motor_supply_power` [W] of each pair of the flat arrays wheel_torque_Nm (n,)
    [N m] and wheel_speed_rad_s (n,) [rad/s], without the base load."""
    out = np.empty(wheel_torque_Nm.shape[0])
    for j in range(wheel_torque_Nm.shape[0]):
        out[j], _ = motor_supply_power(wheel_torque_Nm[j], wheel_speed_rad_s[j], gear_ratio, gearbox_efficiency,
                                       torque_constant_Nm_per_A, winding_resistance_ohm, no_load_current_A,
                                       driver_efficiency)
    return out


@jit
def mechanical_powers(torque_Nm, speed_rad_s):
    """(n,) :func:`mechanical_power` [W] of each pair of the flat arrays torque_Nm (n,) [N m]
    and speed_rad_s (n,) [rad/s]."""
    out = np.empty(torque_Nm.shape[0])
    for j in range(torque_Nm.shape[0]):
        out[j] = mechanical_power(torque_Nm[j], speed_rad_s[j])
    return out
