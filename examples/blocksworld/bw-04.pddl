; A blocks-world problem in the competition's format (IPC 2000, 4 operators): four blocks on the
; table stacked into one tower.  `dmptamp plan --task bw-04.pddl`, `dmptamp run --task bw-04.pddl`.
(define (problem BW-04)
(:domain BLOCKS)
(:objects A B C D)
(:INIT (CLEAR A) (CLEAR B) (CLEAR C) (CLEAR D) (ONTABLE A) (ONTABLE B)
 (ONTABLE C) (ONTABLE D) (HANDEMPTY))
(:goal (AND (ON A B) (ON B C) (ON C D)))
)
