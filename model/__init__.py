"""Float reference and bit-exact golden model of the Nichols et al. (2013) SNN controller."""
