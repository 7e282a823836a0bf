"""Closed loop: hybrid time-varying LQR along a plan and sampled controllers in the simulator."""
