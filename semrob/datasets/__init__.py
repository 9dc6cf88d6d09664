"""Stand-in data sets: seeded generators that write the formats real data comes in."""
