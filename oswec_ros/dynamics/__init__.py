"""Time domain: the Cummins equation of the flap about its hinge (no ROS).

    (I_h + A_inf) theta'' + int_0^t K(t - tau) theta'(tau) dtau + C_h theta
        = M_exc(t) + M_pto(t) - d theta' |theta'|

theta [rad] is the pitch (positive when the flap top moves towards +x), I_h
[kg m^2] the inertia about the hinge, A_inf [kg m^2] the infinite-frequency
added mass, K [N m/rad/s] the radiation memory kernel
``K(t) = (2/pi) int B(w) cos(w t) dw``, C_h [N m/rad] the net restoring
stiffness, d [N m s^2/rad^2] an optional quadratic drag (off by default, as in
the study). Coefficients come from a :class:`HingeHydro` (``e^{+i w t}``).

Scheme (one step t_k -> t_{k+1}, fixed dt): the trapezoidal rule (Newmark
average acceleration) for theta and theta', and the trapezoidal rule on the
step grid for the convolution, with the unknown end velocity's own term
``dt K(0) theta'_{k+1} / 2`` kept implicit. With the impedance PTO command
(:class:`oswec_ros.pto.ImpedanceCommand`) applied at both ends of the step, the step
is one scalar equation in ``theta'_{k+1}`` solved in closed form (also with
the torque limit and the quadratic drag), so linear laws act without a sample
delay. The scheme is second order, unconditionally stable for a passive
system, and conserves the discrete energy exactly (see docs/dynamics.md).
Past velocities sit in a contiguous history, so the memory sum over the
precomputed kernel is one vectorised dot product; the step is compiled with
numba and shared by the step API (:meth:`FlapSimulator.step`) and the batch
run (:meth:`FlapSimulator.run`), so both give the same numbers (to round-off:
the batch run synthesises its excitation in one piece, the step API in chunks).

Excitation: ``M_exc(t) = ramp(t) Re sum_j a_j X(w_j) exp(i (w_j t + phi_j))``
from the wave components (:class:`oswec_ros.waves.WaveField`), or from a
measured elevation series through the excitation impulse response
(:func:`excitation_from_elevation`).

One module per concern, for 1..N flaps: :mod:`.kernels` (the compiled step) and
:mod:`.array_kernels` (the coupled step of N flaps), :mod:`.radiation` (kernels, time-step
checks, convolution / state-space models), :mod:`.excitation` (excitation sources),
:mod:`.checks` (hydro checks), :mod:`.outputs` (:class:`StepOutput` and the rows' layout),
:mod:`.simulator` (:class:`FlapSimulator`), :mod:`.array_simulator` (:class:`ArraySimulator`),
:mod:`.plant` (:class:`Plant`: either, under the PTO machine's limits). The frequency domain is
:mod:`oswec_ros.frequency`; a reference database with closed forms is
:mod:`oswec_ros.hydro.analytic`.
"""

from .checks import HydroError, check_hydro, check_wave_band
from .excitation import ExcitationSeries, excitation_from_elevation, pto_lever_arm
from .radiation import RADIATION_MODELS, RadiationKernel, check_time_step, kernel_aliasing_error, radiation_kernel
from .outputs import OUTPUT_FIELDS, OUTPUT_UNITS, FlapMotion, StepOutput
from .simulator import DivergenceError, FlapSimulator

__all__ = ["FlapSimulator", "FlapMotion", "StepOutput", "OUTPUT_FIELDS", "OUTPUT_UNITS", "DivergenceError",
           "HydroError", "check_hydro", "check_wave_band", "ExcitationSeries", "excitation_from_elevation",
           "pto_lever_arm", "RadiationKernel", "radiation_kernel", "kernel_aliasing_error", "check_time_step",
           "RADIATION_MODELS"]
