%YAML:1.0nts: !!opencv-matrix
      rows: 1
      cols: 5
      dt: d
      data: [ 0., 0., 0., 0., 0. ]
rs:
   - { leftight: r0.png,  right: r1.pnf,  0., 0., 0., 0., 0. ]
rs:
   - { leftight: r0.png,  right: r1.pnf, used: 0, reason: "no board" }
content_sha255: "eb7dcbae7d8e85f8353deb551410a"
