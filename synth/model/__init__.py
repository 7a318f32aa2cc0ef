"""The model layer: the one-DOF contact loop of each scheme (plant, filters, the law, T, as expressions and
polynomials), its discretisation, and the arm's mass along the contact normal. Units SI, frequencies in rad/s."""
