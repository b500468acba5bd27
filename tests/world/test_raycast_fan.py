"""The one-origin fast path of cast_rays equals the broadcasting path bit for bit."""

from __future__ import annotations

import numpy as np

from rldwa.world.raycast import cast_rays, cast_rays_reference


def test_fan_equals_broadcast_and_reference(box_world, rng) -> None:
    blocked, squares = box_world.raycast_arrays()
    angles = np.linspace(-np.pi, np.pi, 97, endpoint=False)
    for _ in range(20):
        x, y = rng.uniform(-0.5, 6.5), rng.uniform(-0.5, 4.5)
        for outside in (True, False):
            fan = cast_rays(squares, box_world.origin, box_world.resolution, x, y, angles,
                            7.0, outside)
            many = cast_rays(squares, box_world.origin, box_world.resolution,
                             np.full(97, x), np.full(97, y), angles, np.full(97, 7.0), outside)
            assert np.array_equal(fan, many)
            ref = cast_rays_reference(blocked, box_world.origin, box_world.resolution, x, y,
                                      angles, 7.0, outside)
            np.testing.assert_allclose(fan, ref, atol=1e-9)


def test_fan_with_a_range_per_ray_equals_broadcast(box_world, rng) -> None:
    squares = box_world.raycast_arrays()[1]
    for _ in range(20):
        x, y = rng.uniform(-0.5, 6.5), rng.uniform(-0.5, 4.5)
        angles = rng.uniform(-4.0, 4.0, 25)
        ranges = rng.uniform(0.0, 9.0, 25)
        for outside in (True, False):
            fan = cast_rays(squares, box_world.origin, box_world.resolution, x, y, angles,
                            ranges, outside)
            many = cast_rays(squares, box_world.origin, box_world.resolution,
                             np.full(25, x), np.full(25, y), angles, ranges, outside)
            assert np.array_equal(fan, many) and (fan <= ranges + 1e-12).all()
