"""sauvim_thrusters: allocation, amplifier simulation and wrench estimation for
underwater vehicles with redundant thrusters (after Hanai, Rosa and Choi)."""
