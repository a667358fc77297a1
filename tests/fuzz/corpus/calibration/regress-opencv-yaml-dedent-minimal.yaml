%YAML:1.
 a: []
s: -