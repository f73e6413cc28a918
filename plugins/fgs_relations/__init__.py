"""forecast-gs first-party spatial relations: definitions, energies, success tests."""
