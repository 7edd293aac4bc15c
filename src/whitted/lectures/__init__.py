"""Walkthrough material: pictures of the lecture's steps, made by the tracer."""
