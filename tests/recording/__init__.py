"""Tests of tankguard.recording."""
