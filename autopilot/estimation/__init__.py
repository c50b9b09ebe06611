"""The state estimator: PX4 EKF2's error-state Kalman filter as a compiled batch kernel.

* ``ekf``: ``ekf_tick`` (one call per vehicle and control tick), ``new_memory`` and the horizon
  accessors for tests (``horizon_state``, ``covariance``, ``horizon_time``);
* ``downsample``, ``predict``, ``fusion``, ``aiding``, ``output``, ``buffers``, ``status``: the
  IMU down-sampler (EKF2_PREDICT_US), the horizon's prediction, scalar updates and measurement
  models, per-sensor control (gates, resets), the output predictor, the ring buffers, the
  status row;
* ``params``: ``EkfParams`` (EKF2's parameters), ``pack_ekf_params``, ``load_ekf_params`` and
  the built-in tunings in ``tunings/``; ``layout``: the packed layouts ``I_*``, ``K_*``,
  ``M_*``, ``ST_*``; ``geo``: pressure altitude and magnetic declination lookups; ``inputs``:
  the filter's input row from the sensor wire row (``link.hil_sensors``).

Sits beside ``autopilot.control``, under the commander: imports only ``link`` and itself.
"""
