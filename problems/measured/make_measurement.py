"""Make the example measurement ``hammer.uff``: a simulated impact-hammer test on the seed's plate.

The base is the seed's 15 kg / 300 N s/m / 37500 N/m mode (50 rad/s, damping ratio 0.2).
Four hits of a 10 ms half-sine of about 100 N, recorded for 4 s at 256 Hz with an
accelerometer; white noise of 0.02 N on the force and 0.2 % of the peak on the response.
Written with pyuff as UFF 58 time histories (function type 1). Deterministic (seed 0):

    python problems/measured/make_measurement.py
    synth identify problems/measured/hammer.uff --out problems/measured/identified
"""

from pathlib import Path

from synth.identify.hammer import HammerTest, simulate, write_time_uff

HERE = Path(__file__).resolve().parent
PLATE = [(15.0, 300.0, 37500.0)]
TEST = HammerTest(rate=256.0, duration=4.0, hits=4, response="a", seed=0)

if __name__ == "__main__":
    print(write_time_uff(HERE / "hammer.uff", simulate(PLATE, TEST)))
