"""The criteria layer: (3.55), the crossing test, passivity and the sampled loop's stability, each with its violation and margins; the certificate; the limits no filter can beat."""
