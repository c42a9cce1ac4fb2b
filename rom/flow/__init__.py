"""Gas and flow: real-gas property and mass-flux tables, flow areas, and the quasi-steady fluid
forcing that turns a lookup table into modal loads."""
