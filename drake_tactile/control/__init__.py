"""Pure numpy task-space control math of the paper's section V."""
