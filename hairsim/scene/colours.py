"""The colour names the renderer accepts (pyvista's CSS, ParaView, Tableau and VTK names
and its one-letter synonyms), lower case without delimiters, so that a scene's colours
are checked without importing the renderer. tests/scene/test_colours.py checks that this
is pyvista's list.
"""

NAMES = frozenset((
    "aliceblue", "alizarincrimson", "antiquewhite", "aqua", "aquamarine", "aureolineyellow", "azure", "b",
    "banana", "beige", "bisque", "black", "blanchedalmond", "blue", "blueviolet", "brick", "brown",
    "brownmadder", "brownochre", "burlywood", "burntsienna", "burntumber", "c", "cadetblue", "cadmiumlemon",
    "cadmiumorange", "cadmiumyellow", "carrot", "cerulean", "chartreuse", "chocolate", "chromeoxidegreen",
    "cinnabargreen", "cobalt", "cobaltgreen", "coldgrey", "coral", "cornflowerblue", "cornsilk", "crimson",
    "cyan", "darkblue", "darkcyan", "darkgoldenrod", "darkgray", "darkgreen", "darkgrey", "darkkhaki",
    "darkmagenta", "darkolivegreen", "darkorange", "darkorchid", "darkred", "darksalmon", "darkseagreen",
    "darkslateblue", "darkslategray", "darkslategrey", "darkturquoise", "darkviolet", "deepcadmiumred",
    "deepcobaltviolet", "deepnaplesyellow", "deepochre", "deeppink", "deepskyblue", "dimgray", "dimgrey",
    "dodgerblue", "eggshell", "emeraldgreen", "englishred", "firebrick", "flesh", "fleshochre", "floralwhite",
    "forestgreen", "fuchsia", "g", "gainsboro", "geraniumlake", "ghostwhite", "gold", "goldenrod", "goldochre",
    "gray", "green", "greenishumber", "greenyellow", "grey", "honeydew", "hotpink", "indianred", "indigo",
    "ivory", "ivoryblack", "k", "khaki", "lampblack", "lavender", "lavenderblush", "lawngreen", "lemonchiffon",
    "lightblue", "lightcadmiumred", "lightcadmiumyellow", "lightcoral", "lightcyan", "lightgoldenrod",
    "lightgoldenrodyellow", "lightgray", "lightgreen", "lightgrey", "lightpink", "lightsalmon", "lightseagreen",
    "lightskyblue", "lightslateblue", "lightslategray", "lightslategrey", "lightsteelblue", "lightviridian",
    "lightyellow", "lime", "limegreen", "linen", "m", "madderlakedeep", "magenta", "manganeseblue", "maroon",
    "marsorange", "marsyellow", "mediumaquamarine", "mediumblue", "mediumorchid", "mediumpurple",
    "mediumseagreen", "mediumslateblue", "mediumspringgreen", "mediumturquoise", "mediumvioletred", "melon",
    "midnightblue", "mint", "mintcream", "mistyrose", "moccasin", "navajowhite", "navy", "oldlace", "olive",
    "olivedrab", "orange", "orangered", "orchid", "palegoldenrod", "palegreen", "paleturquoise",
    "palevioletred", "papayawhip", "paraview", "paraviewbackground", "paraviewbackgroundwarm", "paraviewwarm",
    "peachpuff", "peacock", "permanentgreen", "permanentredviolet", "peru", "pink", "plum", "powderblue",
    "purple", "pv", "r", "raspberry", "rawsienna", "rawumber", "rebeccapurple", "red", "rosemadder",
    "rosybrown", "royalblue", "saddlebrown", "salmon", "sandybrown", "sapgreen", "seagreen", "seashell",
    "sepia", "sienna", "silver", "skyblue", "slateblue", "slategray", "slategrey", "snow", "springgreen",
    "steelblue", "tab:blue", "tab:brown", "tab:cyan", "tab:gray", "tab:green", "tab:olive", "tab:orange",
    "tab:pink", "tab:purple", "tab:red", "tan", "teal", "terreverte", "thistle", "titaniumwhite", "tomato",
    "turquoise", "turquoiseblue", "ultramarine", "ultramarineviolet", "vandykebrown", "venetianred", "violet",
    "violetred", "w", "warmgrey", "wheat", "white", "whitesmoke", "y", "yellow", "yellowgreen", "yellowochre",
    "zincwhite"
))
