"""Planning and NMPC tracking of reverse manoeuvres for a car pulling a trailer."""
