"""The controller's discrete blocks, shared bit for bit by the float reference and the golden
model (they hold no arithmetic of the paper's equations, only timing, comparisons and wiring)."""
