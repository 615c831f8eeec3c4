"""Navigation: the mission store and executor, path-following guidance, loiter and geofence."""
