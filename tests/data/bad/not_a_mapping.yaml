# A YAML document that is a list, not a mapping of sections.
- map
- start
- goal
