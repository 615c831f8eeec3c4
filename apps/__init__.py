"""Programs: the vehicle autopilot (usv-autopilot), the SITL (usv-sitl), the log reader (usv-log)."""
