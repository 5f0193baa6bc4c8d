"""Codes and constants of Pommerman OneVsOne (RULES.md §2, §3), shared by every module."""

# Board codes (RULES.md §3.1).
PASSAGE = 0
RIGID = 1
WOOD = 2
BOMB = 3
FLAMES = 4
FOG = 5
EXTRA_BOMB = 6
INCR_RANGE = 7
KICK = 8
AGENT_DUMMY = 9
AGENT0 = 10  # agent i is drawn as AGENT0 + i

# Actions (RULES.md §3.2).
STOP = 0
UP = 1
DOWN = 2
LEFT = 3
RIGHT = 4
BOMB_ACTION = 5
NUM_ACTIONS = 6
ACTION_NAMES = ("Stop", "Up", "Down", "Left", "Right", "Bomb")

# Row/column offsets indexed by action code (Stop and Bomb do not move).
DIR_ROW = (0, -1, 1, 0, 0, 0)
DIR_COL = (0, 0, 0, -1, 1, 0)

# Game constants (RULES.md §2).
NUM_AGENTS = 2
BOARD_SIZE = 8
NUM_RIGID = 16
NUM_WOOD = 16
NUM_ITEMS = 10
MAX_STEPS = 800
START_AMMO = 1
START_BLAST = 2
AMMO_CAP = 10
BLAST_CAP = 10
NEW_BOMB_LIFE = 10  # created with 9 + 1 and ticked in the laying step (§2, §6.9)
NEW_FLAME_LIFE = 2  # on the board for 3 states (§6.12)
MAX_SEALED_PASSAGES = 4  # accessibility check tolerance (§5.3)

# Column layout of the state arrays (see state.py).
A_ROW, A_COL, A_ALIVE, A_AMMO, A_BLAST, A_KICK = range(6)
B_ROW, B_COL, B_OWNER, B_LIFE, B_BLAST, B_DIR = range(6)
F_ROW, F_COL, F_LIFE = range(3)
C_STEP, C_NBOMBS, C_NFLAMES = range(3)
