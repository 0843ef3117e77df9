"""Astrodynamics: elements, J2 mean and periodic theory, Gauss control matrix, Cowell truth (SI).

Modules: ``constants`` (named Earth constant sets: STANDARD default, PAPER for reproduction),
``elements`` (equinoctial / classical / Cartesian ECI conversions, Kepler's equation),
``kepler`` (two-body propagation of Cartesian states),
``j2_mean`` (mean secular J2 rates (10)-(12) and their exact solution), ``gauss`` (Gauss control
matrix (22)-(23) in RTN, RTN <-> ECI), ``periodic`` (first-order long- and short-periodic terms,
the mean <-> osculating map (13) and its inverse), ``cowell`` (point mass + J2 Cowell propagation).
No rclpy; every function is vectorised over leading batch axes.
"""
