; Eight blocks in three towers, shuffled into two.
(define (problem BW-08)
(:domain BLOCKS)
(:objects A B C D E F G H)
(:INIT (CLEAR C) (CLEAR F) (CLEAR H) (ONTABLE A) (ON B A) (ON C B) (ONTABLE D) (ON E D) (ON F E)
 (ONTABLE G) (ON H G) (HANDEMPTY))
(:goal (AND (ON A E) (ON E H) (ON C F) (ON F B) (ON B D) (ON D G)))
)
