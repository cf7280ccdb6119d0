; Six blocks: a tower reversed, F at the bottom of the new one (a goal on the table, too).
(define (problem BW-06)
(:domain BLOCKS)
(:objects A B C D E F)
(:INIT (CLEAR F) (ONTABLE A) (ON B A) (ON C B) (ON D C) (ON E D) (ON F E) (HANDEMPTY))
(:goal (AND (ONTABLE F) (ON E F) (ON D E) (ON C D) (ON B C) (ON A B)))
)
