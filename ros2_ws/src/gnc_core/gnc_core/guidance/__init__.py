"""Rendezvous guidance: multi-impulse smooth reference trajectory (Sec. 3), genetic-algorithm optimiser (Sec. 4.3) and the NMPC problems (29)/(31) of the NMPC paper (SI)."""
