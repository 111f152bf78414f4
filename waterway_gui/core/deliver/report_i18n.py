"""Report texts in Chinese (``--lang zh``); English is the source language.

Chinese text is set in WenQuanYi Micro Hei, shipped in ``resources/fonts`` and embedded in the PDF
(``report_fonts``): it holds both scripts, so Latin runs are spaced by their own glyphs.
"""

from __future__ import annotations

ZH = {
    "Change report: {0}": "变化检测报告：{0}",
    "Before survey": "前期航测",
    "After survey": "后期航测",
    "Operator": "操作员",
    "Report date": "报告日期",
    "Software": "软件",
    "CRS": "坐标系",
    "<b>{0} changed regions</b>, {1:.2f} m² changed": "<b>{0} 个变化区域</b>，变化面积 {1:.2f} 平方米",
    " ({0:.2f} % of the {1:.0f} m² common coverage).": "（占 {1:.0f} 平方米 共同覆盖区的 {0:.2f} %）。",
    "<b>No change was detected</b> above the threshold in the common coverage.": "<b>共同覆盖区内未检测到</b>高于阈值的变化。",
    "Overview: after DOM with the change classes": "总图：后期正射影像与变化分级",
    "Legend": "图例",
    "Coordinates in metres, EPSG:{0}. Transparent: below the threshold; white: outside the coverage.":
        "坐标单位为米，EPSG:{0}。透明：低于阈值；白色：覆盖范围以外。",
    "Before, after and change": "前期、后期与变化",
    "before": "前期", "after": "后期", "change": "变化",
    "Method and parameters": "方法与参数",
    "Parameter": "参数", "Value": "取值",
    "POS refinement": "POS 优化方法",
    "POS accuracy assumed (1σ)": "假定的 POS 精度 (1σ)",
    "GNSS {0:g} m horizontal, {1:g} m vertical, attitude {2:g}° (non-RTK defaults; RTK flags override)":
        "GNSS 水平 {0:g} m，高程 {1:g} m，姿态 {2:g}°（非 RTK 默认值；有 RTK 标志时以其为准）",
    "Band weights (R, G, B)": "波段权重 (R, G, B)",
    "Threshold": "阈值",
    "Minimum region area": "最小区域面积",
    "Radiometric normalisation": "辐射归一化",
    "on": "开启", "off (paper's plain variant)": "关闭（论文原始方法）",
    "Co-registration of the epochs": "两期影像配准",
    "affine + local shift field": "仿射 + 局部位移场", "off": "关闭",
    "Ground sampling distance": "地面分辨率",
    "DOM storage": "DOM 存储方式",
    "lossless ({0})": "无损 ({0})",
    "JPEG (YCbCr, lossy)": "JPEG (YCbCr，有损)",
    "Accuracy": "精度",
    "Seam error at check points (median / p95 px)": "检查点接缝误差（中位数 / p95 像素）",
    "Check points: a share of every pair's tie points held out of the refinement, and a fresh matching pass under the refined POS; the solver never saw them, so a wrong solution that the fitted ties agree with shows here.":
        "检查点：每对影像留出一部分连接点不参与优化，并在优化后的 POS 下重新匹配；解算从未使用它们，因此连接点无法显示的错误解会在此显现。",
    "disagree with their neighbours at the check points (the map may be wrong there)": "在检查点处与相邻影像不一致（该处地图可能有误）",
    "share no check point with any neighbour they overlap (not verified)": "与重叠的相邻影像没有共同检查点（未验证）",
    "suspect POS left as recorded (weak or ambiguous image evidence)": "可疑 POS，保持原记录（影像证据弱或有歧义）",
    "{0} frame(s) {1}: {2}": "{0} 张影像{1}：{2}",
    "Measure": "指标", "Before": "前期", "After": "后期",
    "Seam error, raw POS (median / p95 px)": "接缝误差，原始 POS（中值 / p95 像素）",
    "Seam error, refined POS (median / p95 px)": "接缝误差，优化后 POS（中值 / p95 像素）",
    "Frames": "影像数",
    "Co-registration residual (px)": "配准残差（像素）",
    "{0}: EKF innovation per exposure (px, before the update)": "{0}：各曝光点 EKF 新息（像素，更新前）",
    "Statistics and changed regions": "统计与变化区域",
    "id": "编号", "area m²": "面积（平方米）", "m²": "平方米", "centroid E": "质心 E", "centroid N": "质心 N", "lat": "纬度",
    "lon": "经度", "mean D": "平均 D", "max D": "最大 D",
    "No region to list.": "无变化区域。",
    "Atlas: region {0}": "图集：区域 {0}",
    "Region {0}: {1:.2f} m², centroid E {2} N {3} ({4:.6f}°, {5:.6f}°), mean D {6}, max D {7}":
        "区域 {0}：{1:.2f} 平方米，质心 E {2} N {3}（{4:.6f}°，{5:.6f}°），平均 D {6}，最大 D {7}",
    "Limitations": "局限性",
    "Absolute accuracy: without ground control points the position, height (scale) and heading of a whole flight are only as good as the drone's GNSS; the refinement removes the seams between frames, and the after epoch is co-registered on the before epoch, but the map as a whole may be offset by metres from its true position.":
        "绝对精度：没有地面控制点时，整个架次的位置、高度（比例尺）和航向只能达到无人机 GNSS 的精度；优化消除了像片之间的接缝，后期影像已配准到前期影像，但整幅地图可能与真实位置相差数米。",
    "Water: the river surface changes with level, turbidity and sun glint; areas that are calm water in both epochs are left out of the analysis, and changes under water are not seen.":
        "水面：河面随水位、浊度和太阳耀斑变化；两期均为平静水面的区域不参与分析，水下变化无法发现。",
    "Waterway Inspector change report — {0}": "航道巡检变化检测报告 — {0}",
    "page {0}": "第 {0} 页",
    " and above": " 及以上",
    "class": "类别", "sev.": "等级", "comment": "备注", "unreviewed": "未审核",
    "erosion": "侵蚀", "scour": "冲刷", "deposition": "淤积", "rockfall / collapse": "落石 / 坍塌",
    "revetment or dike damage": "护岸或坝体损坏", "vegetation": "植被", "water-level effect": "水位影响",
    "false alarm": "误报", "other": "其他",
    "new construction": "新建工程", "encroachment": "侵占",
    "; computed in EPSG:{0}, deliverables *_epsg{1}.tif": "；在 EPSG:{0} 中计算，成果为 *_epsg{1}.tif",
    "drawn": "手绘", "merged": "合并", "split": "拆分",
    "(drawn by the inspector)": "（巡检人员手绘）", "(merged by the inspector)": "（巡检人员合并）",
    "(a part split off by the inspector)": "（巡检人员拆分所得）",
    "<b>{0}</b>, severity {1}: {2}": "<b>{0}</b>，严重程度 {1}：{2}",
    "Inspector review: {0} of {1} listed regions reviewed; {2} unreviewed; {3} false alarm(s) left out. "
    "Regions are grouped by class, then severity (3 = most severe).":
        "巡检审核：所列 {1} 个区域中已审核 {0} 个，未审核 {2} 个；已剔除误报 {3} 个。区域按类别分组，再按严重程度排序（3 为最严重）。",
    "The inspector drew {0} region(s) by hand, made {1} by merging and {2} by splitting; these replace the "
    "detected regions they cover.":
        "巡检人员手绘区域 {0} 个，合并得到 {1} 个，拆分得到 {2} 个；它们取代其覆盖的检测区域。",
    "Threshold: the change map depends on the threshold on D, found automatically from the histogram of D (the Methods table says how); the inspector should confirm each region on the before/after images before acting on it.":
        "阈值：变化图取决于 D 的阈值，该阈值由 D 的直方图自动确定（方法表说明了方式）；巡检人员应在前后期影像上逐一确认各区域后再采取措施。",
    "Lighting: moved shadows and seasonal vegetation can be detected as change unless the shadow and vegetation options are on; IR-MAD takes up a global change of brightness, contrast and colour balance between the flights, but not a different exposure of each frame.":
        "光照：除非开启阴影和植被选项，移动的阴影和季节性植被可能被检测为变化；IR-MAD 可吸收两次飞行之间整体的亮度、对比度和色彩平衡变化，但无法吸收各帧曝光的差异。",
    "; regions grown down to {0}": "；区域向下生长至 {0}",
    "Change method": "变化检测方法",
    "Change magnitude D": "变化强度 D",
    "not used by IR-MAD": "IR-MAD 不使用",
    "by the IR-MAD fit itself": "由 IR-MAD 拟合本身完成",
    "signif.": "显著性",
    "IR-MAD (iteratively reweighted multivariate alteration detection, Nielsen 2007): canonical correlation of the two epochs' bands, insensitive to a change of brightness, contrast or colour balance":
        "IR-MAD（迭代加权多元变化检测，Nielsen 2007）：两期波段的典型相关分析，对亮度、对比度或色彩平衡的变化不敏感",
    "multi-band difference D = sqrt(Σ w_i ΔI_i²) (the paper's eqs. 9-11)": "多波段差分 D = sqrt(Σ w_i ΔI_i²)（论文式 9-11）",
    "10·sqrt(Z), Z = Σ (MAD_i/σ_i)² chi-square distributed on unchanged ground (tenths of a standard deviation)":
        "10·sqrt(Z)，Z = Σ (MAD_i/σ_i)² 在未变化地物上服从卡方分布（以十分之一标准差为单位）",
    "digital numbers (0-255) of the weighted band difference": "加权波段差分的灰度值（0-255）",
    "The {0} most significant of {1} regions are listed (significance = area × mean D / threshold); {2} more are in changes.csv and changes.geojson in the run folder.":
        "列出了 {1} 个区域中最显著的 {0} 个（显著性 = 面积 × 平均 D / 阈值）；其余 {2} 个见运行文件夹中的 changes.csv 和 changes.geojson。",
    "fit for measurement": "可用于量测",
    "usable with visible seams": "可用，但接缝可见",
    "not usable": "不可用",
    "unverified (no check point)": "未验证（无检查点）",
    "Frames to blame: {0}.": "问题影像：{0}。",
    "map <font color='{0}'><b>{1}</b></font> ({2}).": "地图<font color='{0}'><b>{1}</b></font>（{2}）。",
    "Yaw noise per exposure, estimated / assumed": "每张影像航向角噪声，估计值 / 假定值",
    "Tilt noise per exposure, estimated / assumed": "每张影像倾角噪声，估计值 / 假定值",
    "Height noise per exposure, estimated / assumed": "每张影像高程噪声，估计值 / 假定值",
    "Tie point noise, estimated / assumed": "连接点噪声，估计值 / 假定值",
    "Ground against the take-off point (m)": "地面相对起飞点高差（米）",
    "Ground slope (%), up towards (grid °)": "地面坡度（%），上坡方向（坐标北起 °）",
    "level": "水平",
    "Normalised residuals, chi-square / dof": "归一化残差，卡方 / 自由度",
    "{0} regions below {1:g} m² not listed, total {2:.2f} m².": "{0} 个面积小于 {1:g} 平方米的区域未列出，合计 {2:.2f} 平方米。",
    "Outlined in blue: the regions of the table, with their numbers.": "蓝色轮廓：表中所列区域及其编号。",
    "Reporting minimum area": "报告最小面积",
    ": ": "：",
    "{0:g} m² (smaller regions are counted in the totals, not listed)": "{0:g} 平方米（更小的区域计入总数，但不列出）",
}


def translator(lang: str):
    """A function returning the text in ``lang`` ("en" or "zh")."""
    if lang == "en":
        return lambda text: text
    if lang != "zh":
        from ..errors import WaterwayError

        raise WaterwayError(f"report language {lang!r} is not available (en, zh)")
    return lambda text: ZH.get(text, text)
