"""The Thermogis Processing provider and its algorithms (one module per step)."""
