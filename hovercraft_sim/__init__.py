"""Simulated fully actuated hovercraft: worlds, dynamics, eye, batch runner and tools."""
