%YAML:1.0
 a: []
s: -
