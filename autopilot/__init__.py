"""The autopilot: nested-loop controllers (inner PD/SMC/BSC, outer PD position), mixer, gains."""
