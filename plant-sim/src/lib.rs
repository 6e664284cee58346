//! The simulated plant: the article's drive model of the 70-m subreflector positioner.
