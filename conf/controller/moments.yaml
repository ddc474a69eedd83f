# The paper's law (section II): v = -gain * L^+ f(I) with the 6x6 interaction matrix of the
# decoupled moments estimated at teach-in. Lengths are fractions of the working distance.
name: moments
gain: 0.3
interaction: full            # full | diagonal (only L's diagonal, for comparison)
max_translation: 0.05        # twist saturation per control period (one common factor)
max_rotation_deg: 4.0
# arms (fewer motions than moments): weigh each moment by the inverse norm of its row of L
normalise_rows: true
