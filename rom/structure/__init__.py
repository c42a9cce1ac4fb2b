"""Structure: reed and retainer as Euler-Bernoulli beam elements, their modes, contact points
and static shapes."""
