"""F' with only the lowest sensor loaded stays bounded when the face is just above it."""
import numpy as np

from pipeline.reduce.impact import force_per_width


def test_single_sensor_line_is_floored_at_twice_the_sensor_height():
    z = np.array([0.015, 0.045, 0.075])
    p1 = 1000.0
    P = np.array([[p1], [0.0], [0.0]])
    thresholds = np.full(3, 10.0)
    # a face at 1.6 cm, 1 mm above the sensor: the unfloored line gives p1 eta^2 / (2 (eta - z1))
    # = 128 N/m; floored at 2 z1 the triangle with p_bed = 2 p1 gives 2 p1 z1 = 30 N/m
    force, _ = force_per_width(z, P, thresholds, 0.3, face_height_m=np.array([0.016]))
    assert abs(force[0] - 2 * p1 * 0.015) < 1e-9
    # a face well above: unchanged, exact for the linear profile vanishing at eta
    force, _ = force_per_width(z, P, thresholds, 0.3, face_height_m=np.array([0.04]))
    assert abs(force[0] - p1 * 0.04**2 / (2 * (0.04 - 0.015))) < 1e-9
