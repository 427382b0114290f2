# Issue 23 (bigger networks): two cars follow each other through a two-way stretch and must wait
# inside it for a car crossing at its far end; only the counting stretch controller lets them.
#
#   a --9-- p ------20------ q --14-- r        path P: a -> p -> q -> r (car 1 at 3, car 2 at 0)
#           |                |                 path Q: q -> p -> f      (car 3 at q)
#           5                |                 path Z: z1 -> q -> z2    (car X at z1)
#           f        z1 --44-- q --20-- z2
#
# e = 3. p_q is two-way (P forward, Q backward): one stretch. Car 3 starts inside it, so cars 1
# and 2 enter it at p only after car 3 has left it there (t = 20) and e later: car 1 at 23 (it
# drives to p and waits there). Car X alone passes q at 44 and is done at 64, a lower bound.
#
# With counting: X passes q at 44 undisturbed; car 1 reaches q at 43 and waits there, inside
# p_q, until q is free again (47): done at 61. Car 2 leaves its start at 20 (car 3 at p), is at p
# at 29, at q at 49, waits inside p_q until 50 (e after car 1): done at 64. Optimum 64.
#
# Without it (nobody waits inside a stretch: the controller before the counting one) X can only
# pass q at 44 if car 1 reaches q no sooner than 47 and car 2 no sooner than 50, and car 2 is done
# by 64 only if it passes q at 50 exactly, so car 1 at 47 exactly: it would have to enter p at 27.
# Waits end at events only (the non-lazy semantics), and while car 1 waits at p nothing happens
# between 25 (car 3 done) and 44 (car 2 cannot come up behind it: the lane before p holds one car).
# So X waits for car 1 (car 1 at q at 43, X at 46: done 66), or car 2 is later: the optimum there
# was 66.
# expect: reached 64
name: plan_stretch_queue
params:
  security_distance: 3
nodes:
  a: {x: 0, y: 0}
  p: {x: 9, y: 0}
  q: {x: 29, y: 0}
  r: {x: 39, y: 0}
  f: {x: 9, y: -5}
  z1: {x: 29, y: 44}
  z2: {x: 29, y: -20}
sections:
  - {from: a, to: p, length: 9}
  - {from: p, to: q, length: 20}
  - {from: q, to: r, length: 14}
  - {from: p, to: f, length: 5}
  - {from: z1, to: q, length: 44}
  - {from: q, to: z2, length: 20}
paths:
  P: [a, p, q, r]
  Q: [q, p, f]
  Z: [z1, q, z2]
cars:
  - {id: 1, path: P, start: 3, goal: {node: r}}
  - {id: 2, path: P, start: 0, goal: {node: r}}
  - {id: 3, path: Q, start: 0, goal: {node: f}}
  - {id: X, path: Z, start: 0, goal: {node: z2}}
