"""Arrays of flaps: layout files, multi-body BEM with interaction, the N-flap Cummins core, q and array energy.

``layout`` (array device files -> :class:`FlapArray`), ``bem`` / ``database`` / ``bemio``
(multi-body Capytaine BEM -> :class:`ArrayHydro`, cached; BEMIO body-to-body HDF5 and NetCDF),
``simulator`` (:class:`ArraySimulator`: one step at a time with a per-flap command list, or
a whole record), ``run`` (headless runs with per-flap PTOs and the per-flap breakdown),
``interaction`` (frequency domain, interaction factor q, spacing sweep), ``aep`` (the array's
power matrices and MAEP). No ROS.
"""
