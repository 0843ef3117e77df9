# The mission (scenarios/mission.yaml) with the attitude plant's field the IGRF-14 (degree 13, the
# coefficients ppigrf ships, evaluated at the orbit plant's servicer position) instead of the tilted
# dipole: everything else is the mission's. The controller still designs its gain (30) from the
# dipole parameters (its onboard model). Field epoch 2025-01-01 (t = 0), the ECI -> ECEF angle the
# GMST of the epoch + earth_rate_radps t (gnc_core/attitude/igrf.py).
scenario:
  extends: mission
  description: 'The mission in the IGRF-14 field (2025-01-01): detumble, online-designed NMPC rendezvous under J2, hold'

attitude_plant:
  ros__parameters:
    field_model: igrf
    field_epoch_utc: '2025-01-01T00:00:00'
