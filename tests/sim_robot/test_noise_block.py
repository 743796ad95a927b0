"""Sensor noise drawn a block of ticks at a time is the noise the ticks would draw one by one."""

from __future__ import annotations

import numpy as np

from tankguard.sim_robot.noise_block import NoiseBlock


def test_a_block_gives_the_numbers_of_one_draw_a_tick_across_block_edges() -> None:
    scale = np.linspace(0.1, 2.1, 21)
    one_by_one = np.random.default_rng(7)
    blocks = NoiseBlock(np.random.default_rng(7), scale, ticks=5)
    for tick in range(17):  # three refills, one partly used
        expected = one_by_one.standard_normal(21) * scale
        np.testing.assert_array_equal(blocks.row(), expected, err_msg=f"tick {tick}")


def test_nothing_is_drawn_before_the_first_row() -> None:
    rng = np.random.default_rng(3)
    NoiseBlock(rng, np.ones(7))
    # The generator is untouched: its next draw is the one a fresh generator of the seed makes.
    assert rng.standard_normal() == np.random.default_rng(3).standard_normal()
